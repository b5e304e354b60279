# Copyright 2026 The dftc_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Controller latency in realtime mode: odometry at 100 Hz and 1 kHz into a real fts_controller.

A probe process publishes nav_msgs/Odometry on ``odom`` every Δt (a thread sleeping to
absolute deadlines) and, half a period later, when trajectory_publisher would, the preview
(trajectory_msgs/MultiDOFJointTrajectory on ``reference``, 50 points from t_{k+1}, a new
window once less than half of the last lies ahead: one per 25 samples) to a real
``fts_controller --ros-args --params-file config/enu_helix.yaml -p use_sim_time:=false
[-p dt:=0.001]`` process (the DDS environment of bench/ros_common.py, a
fresh random domain, a namespace of its own). The states are those of the offline closed
loop of the same law, so the controller sees a consistent run and stays on its normal path;
the messages are serialized before the run, so the probe's per-sample cost is two publishes
of ready bytes. For the WrenchStamped stamped t_k the probe keeps the DDS stamps
(``source_timestamp``: the controller's write; ``received_timestamp``: the probe's
reception) and takes the answers in batches every 10 ms, so its own executor delay counts
nowhere. Round trip = reception - the probe's wall time just before publishing odom_k;
to write = the node's write - the probe's wall time just after publishing odom_k: the
one-way transit of the odometry (the same for the echo node) plus the node's own time from
its arrival to the force's write, including rclpy's wake-up, take and deserialisation. The
controller's own figures on /diagnostics (its last 1000 samples) are kept too:
``node_latency``, from the middleware's reception of odom_k to the force's publication, and
``node_processing``, from the law call to the publication. Baseline: the same probe against
an echo node (bench/ros_pingpong.py ``pong``, a bare rclpy node that answers each Odometry at
once), in the same run. The first second is
warm-up; a sample with no force 0.5 s after the last odometry is skipped; CPU share is
utime + stime from /proc/<pid>/stat over the measured window, in per cent of one core.

Run alone: ``python bench/ros_latency.py [--quick]`` prints the figures as JSON;
``python bench/ros_latency.py --rate 1000 --seconds 10 [--target echo]`` one measurement.
"""

from __future__ import annotations

import argparse
import gc
import json
from pathlib import Path
import sys
import threading
import time

from common import Figure
import numpy as np
from ros_common import (
    busy_cores,
    cpu_seconds,
    machine_ticks,
    probe_run,
    quoted,
    ROOT,
    shm_transport,
)
import ros_pingpong

NAME = 'ros_latency'
TITLE = ('Controller latency, realtime mode: odometry at 100 Hz and 1 kHz into a real '
         'fts_controller, against an echo node')
COMMAND = 'bash .ci/dev bench --only ros_latency'
SCRIPT = Path(__file__).resolve()
CONFIG = ROOT / 'config' / 'enu_helix.yaml'
PREVIEW_POINTS = 50  # as trajectory_publisher sends them (preview_points, config/*.yaml)
WARMUP_S = 1.0
DRAIN_S = 0.5      # s after the last odometry before unanswered samples count as skipped
DRAIN_PERIOD = 0.01  # s between the probe's batches of taking answers
DIAGNOSTICS_AFTER = 250_000_000  # ns after the last odometry: later reports are ignored
MATCH_TIMEOUT = 30.0


def controller_command(rate: float) -> list[str]:
    """Return the command of this benchmark's fts_controller at ``rate`` Hz (Δt = 1/rate)."""
    argv = ['fts_controller', '--ros-args', '--params-file', str(CONFIG),
            '-p', 'use_sim_time:=false']
    if rate != 100:
        argv += ['-p', f'dt:={1.0 / rate:g}']
    return argv


def measure(rate: float, seconds: float, target: str = 'controller') -> dict:
    """One probe run against ``target`` (``controller`` or ``echo``) on a fresh domain."""
    if target == 'controller':
        argv = controller_command(rate)
        launched = argv + ['-r', '__ns:={namespace}']
    else:
        argv = [sys.executable, str(ros_pingpong.SCRIPT), '--role', 'pong']
        launched = argv + ['--namespace', '{namespace}']
    result = probe_run(launched, [sys.executable, str(SCRIPT), '--role', 'probe', '--rate',
                                  f'{rate:g}', '--seconds', f'{seconds:g}', '--target', target,
                                  '--namespace', '{namespace}', '--target-pid', '{pid}'],
                       target, seconds + WARMUP_S + MATCH_TIMEOUT + 60.0, 'dftc_latency_')
    result.update(target=target, command=quoted(argv))
    return result


def run(quick: bool = False) -> list[Figure]:
    durations = {100: 5.0, 1000: 3.0} if quick else {100: 20.0, 1000: 10.0}
    figures = []
    for rate, seconds in durations.items():
        ours = measure(rate, seconds, 'controller')
        echo = measure(rate, seconds, 'echo')
        label = '100hz' if rate == 100 else '1khz'
        common = {'rate_hz': rate, 'seconds': seconds, 'preview_points': PREVIEW_POINTS,
                  'sent': ours['sent'], 'answered': ours['answered'],
                  'skipped': ours['skipped'], 'late': ours['late'],
                  'echo_skipped': echo['skipped'],
                  'send_interval_p99_ms': ours['send_interval_ms']['p99'],
                  # the probe's own wake-up delay: the machine's scheduling noise
                  'probe_late_p99_us': ours['send_lateness']['p99'],
                  'echo_probe_late_p99_us': echo['send_lateness']['p99'],
                  'others_busy_cores': round(ours['others_busy_cores'], 2),
                  'shm_transport': ours['shm_transport'],
                  'probe_cpu_pct': ours['cpu_probe_pct'],
                  'controller_status': ours['diagnostics'].get('message', ''),
                  # since start-up, warm-up included: samples the node saw missing, rejected
                  'controller_gaps': _number(ours['diagnostics'].get('gaps')),
                  'controller_rejected': _number(ours['diagnostics'].get('rejected')),
                  # the node's own figures over its last 1000 samples, from its last
                  # /diagnostics report of the run: DDS reception -> publish (latency) and
                  # law call -> publish (processing)
                  'node_latency_p50_us': _number(ours['diagnostics'].get('latency_p50_us')),
                  'node_latency_p99_us': _number(ours['diagnostics'].get('latency_p99_us')),
                  'node_processing_p50_us': _number(
                      ours['diagnostics'].get('processing_p50_us')),
                  'node_processing_p99_us': _number(
                      ours['diagnostics'].get('processing_p99_us')),
                  'controller_command': ours['command']}
        target = {('1khz', 'write', 99): 'p99 ≤ 0.5 ms in the node, no sample skipped (this '
                                         'figure adds the one-way transit: an upper bound)'}
        for kind, what in (('rtt', 'round trip, odom_k sent → force_k received by the probe'),
                           ('write', 'odom_k sent → force_k written by the node (one-way '
                                     'transit + the node)')):
            for q in (50, 99):
                figures.append(Figure(
                    f'latency_{label}_{kind}_p{q}', ours[kind][f'p{q}'], echo[kind][f'p{q}'],
                    'µs', 'lower', f'{what}, {rate} Hz, p{q}',
                    f'the same probe against an echo node (rclpy, no dftc_ros code), p{q}',
                    target.get((label, kind, q), ''), COMMAND,
                    dict(common, max_us=ours[kind]['max'], echo_max_us=echo[kind]['max'])))
        node_p99 = common['node_latency_p99_us']
        if node_p99 is not None:
            figures.append(Figure(
                f'latency_{label}_node_p99', node_p99, ours['send_lateness']['p99'],
                'µs', 'lower', f"fts_controller's own figure on /diagnostics at {rate} Hz: "
                'DDS reception of odom_k → force_k published, p99 of its last 1000 samples '
                '(details: the p50, and the processing from the law call on)',
                "the probe's own wake-up lateness p99 in the same run: the tail of a thread "
                'sleeping to deadlines on this machine', 'p99 ≤ 0.5 ms, no sample skipped'
                if label == '1khz' else '', COMMAND, dict(common)))
        figures.append(Figure(
            f'latency_{label}_cpu_share', ours['cpu_target_pct'], echo['cpu_target_pct'],
            '% of a core', 'lower', f'fts_controller CPU share at {rate} Hz (utime + stime)',
            'the echo node at the same rate', 'reported', COMMAND, dict(common)))
    return figures


def _number(text, missing=''):
    """Return a /diagnostics value as a float, ``missing`` if it is absent or not a number."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return missing


def window_starts(total: int) -> list[int]:
    """
    Return the samples at which trajectory_publisher sends a window, over ``total`` samples.

    Its rule: a new window from t_{k+1} once less than half of the last one lies ahead, so
    one message per n/2 samples (n = ``PREVIEW_POINTS``).
    """
    starts, end = [0], PREVIEW_POINTS
    for k in range(total):
        if end - (k + 1) < max(3, PREVIEW_POINTS // 2):
            starts.append(k + 1)
            end = k + 1 + PREVIEW_POINTS
    return starts


def take_in_batches(executor, state: dict, sent_all, drain_s: float) -> None:
    """
    Take the answers in batches until ``drain_s`` after the last send (``sent_all`` set).

    Their times are the DDS reception stamps, so the probe need not wake for each one, and
    stays light next to the controller; the subscription callbacks count ``state['taken']``.
    """
    drain_until = None
    while drain_until is None or time.monotonic() < drain_until:
        time.sleep(DRAIN_PERIOD)
        idle = 0
        while idle < 2:  # a spin_once(0) that ends a wait's batch takes nothing: two in a
            before = state['taken']  # row that take nothing mean none is waiting
            executor.spin_once(timeout_sec=0)
            idle = idle + 1 if state['taken'] == before else 0
        if drain_until is None and sent_all.is_set():
            drain_until = time.monotonic() + drain_s


# -- the probe ------------------------------------------------------------------------------
def closed_loop(dt: float, samples: int):
    """States and preview points of the offline closed loop of config/enu_helix.yaml at Δt."""
    from dftc_ros.config import scenario_of
    from dftc_ros.core.simulate import run_scenario
    from dftc_ros.core.trajectory import trajectory_from
    from dftc_ros.sim.cases import case_params
    scenario = scenario_of(case_params(CONFIG, dt=dt, t_final=samples * dt))
    return (run_scenario(scenario), trajectory_from(scenario.trajectory),
            scenario.controller.world_frame)


def stats(values_ns) -> dict:
    a = np.sort(np.asarray(values_ns, dtype=float)) * 1e-3  # µs
    if a.size == 0:
        return {'p50': float('nan'), 'p99': float('nan'), 'max': float('nan')}
    return {'p50': float(np.percentile(a, 50)), 'p99': float(np.percentile(a, 99)),
            'max': float(a[-1])}


def probe_main(args) -> int:
    from dftc_ros.core.model import State
    from dftc_ros.core.timing import dt_nanoseconds
    from dftc_ros.ros import conversions, qos
    from dftc_ros.sim.recorder import header_stamp_ns
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import serialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    dt = 1.0 / args.rate
    dt_ns = dt_nanoseconds(dt)
    warmup = int(round(WARMUP_S * args.rate))
    total = warmup + int(round(args.seconds * args.rate))
    loop, trajectory, frame = closed_loop(dt, total + 1)
    # Serialized once here: the probe's per-sample cost is a publish of ready bytes.
    odoms = [serialize_message(conversions.state_to_odometry(
        State(loop.position[k], loop.velocity[k]), k * dt_ns, frame,
        'base_link')) for k in range(total)]
    starts = window_starts(total)
    references = {k: serialize_message(conversions.preview_to_trajectory(
        trajectory.preview(k, dt, PREVIEW_POINTS), k * dt_ns, dt_ns, frame))
        for k in starts}
    del loop
    gc.collect()

    rclpy.init()
    node = rclpy.create_node('latency_probe', namespace=args.namespace)
    odom_pub = node.create_publisher(Odometry, 'odom', qos.CONTROL)
    reference_pub = node.create_publisher(MultiDOFJointTrajectory, 'reference', qos.CONTROL)
    sent_before = np.zeros(total, dtype=np.int64)
    sent_after = np.zeros(total, dtype=np.int64)
    lateness = np.zeros(total, dtype=np.int64)  # of each odometry send after its deadline
    written = np.zeros(total, dtype=np.int64)   # force source_timestamp
    received = np.zeros(total, dtype=np.int64)  # force received_timestamp
    state = {'diagnostics': {}, 'taken': 0}
    sent_all = threading.Event()

    def snapshot():
        return time.process_time(), cpu_seconds(args.target_pid), time.time_ns(), machine_ticks()

    def send():
        """odom_k at t_0 + k·Δt; half a period later, when due, the preview from t_{k+1}."""
        period = dt_ns
        start = time.monotonic_ns() + period
        if controller:                  # the first window, as trajectory_publisher sends it
            reference_pub.publish(references[0])
        for k in range(total):
            for j, deadline in ((0, start + k * period), (1, start + k * period + period // 2)):
                wait = deadline - time.monotonic_ns()
                if wait > 0:
                    time.sleep(wait * 1e-9)
                if j == 0:
                    if k == warmup:
                        state['cpu'] = snapshot()
                    lateness[k] = time.monotonic_ns() - deadline
                    sent_before[k] = time.time_ns()
                    odom_pub.publish(odoms[k])
                    sent_after[k] = time.time_ns()
                elif controller and k + 1 in references:
                    reference_pub.publish(references[k + 1])
        state['cpu_end'] = snapshot()  # the measured window ends with the last send
        sent_all.set()

    def on_force(data, info):
        state['taken'] += 1
        k, rest = divmod(header_stamp_ns(data), dt_ns)
        if rest or not 0 <= k < total or received[k]:
            return  # a failsafe output or a repeat
        written[k] = info['source_timestamp']
        received[k] = info['received_timestamp']

    def on_diagnostics(msg):
        state['taken'] += 1
        if 'cpu_end' in state and time.time_ns() - state['cpu_end'][2] > DIAGNOSTICS_AFTER:
            return  # keep the report of the run, not of the stale odometry after it
        for status in msg.status:
            if status.name.startswith(args.namespace + '/'):  # this run's controller
                state['diagnostics'] = {'level': int.from_bytes(status.level, 'little')
                                        if isinstance(status.level, bytes) else status.level,
                                        'message': status.message,
                                        **{v.key: v.value for v in status.values}}

    force_sub = node.create_subscription(WrenchStamped, 'force_setpoint', on_force,
                                         qos.CONTROL, raw=True)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, qos.DIAGNOSTICS)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    controller = args.target == 'controller'
    sender = threading.Thread(target=send, daemon=True)
    try:
        deadline = time.monotonic() + MATCH_TIMEOUT
        while (odom_pub.get_subscription_count() < 1 or force_sub.get_publisher_count() < 1
               or (controller and reference_pub.get_subscription_count() < 1)):
            if time.monotonic() > deadline:
                print(f'probe: the {args.target} did not match', file=sys.stderr)
                return 1
            executor.spin_once(timeout_sec=0.01)
        shm = shm_transport()
        if controller:
            reference_pub.publish(references[0])
        sender.start()
        take_in_batches(executor, state, sent_all, DRAIN_S)
        sender.join()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    cpu_start, cpu_end = state['cpu'], state['cpu_end']
    window = (cpu_end[2] - cpu_start[2]) * 1e-9
    ours = (cpu_end[0] - cpu_start[0] + cpu_end[1] - cpu_start[1]) / window
    busy = busy_cores(cpu_start[3], cpu_end[3])
    measured = slice(warmup, total)
    answered = received[measured] > 0
    before, after = sent_before[measured][answered], sent_after[measured][answered]
    w, r = written[measured][answered], received[measured][answered]
    back = r - w
    # the force of k came after odom_{k+1} had been sent
    late = int(np.sum((received[warmup:total - 1] > sent_before[warmup + 1:total])))
    print(json.dumps({
        'rate_hz': args.rate, 'sent': total - warmup, 'answered': int(answered.sum()),
        'skipped': int((~answered).sum()), 'late': late,
        'rtt': stats(r - before), 'write': stats(w - after), 'return_leg': stats(back),
        'publish_call': stats(after - before),
        'send_interval_ms': {k: v * 1e-3 for k, v in
                             stats(np.diff(sent_before[measured])).items()},
        'send_lateness': stats(lateness[measured]),
        'cpu_target_pct': 100 * (cpu_end[1] - cpu_start[1]) / window,
        'cpu_probe_pct': 100 * (cpu_end[0] - cpu_start[0]) / window,
        'machine_busy_cores': busy, 'others_busy_cores': busy - ours,
        'taken': state['taken'], 'shm_transport': shm,
        'window_s': window, 'diagnostics': state['diagnostics']}), flush=True)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--role', choices=('probe',), help='(internal) the probe process')
    ap.add_argument('--rate', type=float, help='odometry rate, Hz (one measurement)')
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--target', choices=('controller', 'echo'), default='controller')
    ap.add_argument('--namespace', default='/', help='(internal) of the probe and target')
    ap.add_argument('--target-pid', type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument('--quick', action='store_true')
    args = ap.parse_args(argv)
    if args.role == 'probe':
        return probe_main(args)
    if args.rate:
        print(json.dumps(measure(args.rate, args.seconds, args.target), indent=2,
                         ensure_ascii=False))
        return 0
    print(json.dumps([f.as_json() for f in run(args.quick)], indent=2, ensure_ascii=False))
    return 0


if __name__ == '__main__':
    sys.exit(main())
