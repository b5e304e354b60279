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
Controller processing in timer mode: fts_controller sampling on its own 1 kHz wall timer.

A probe process publishes nav_msgs/Odometry on ``odom`` at 1 kHz (a thread sleeping to
absolute deadlines), each stamped with its wall-clock deadline, as a motion-capture bridge
would, and, half a period later, the preview windows of bench/ros_latency.py (50 points,
a new one once less than half of the last lies ahead) stamped on the same wall-clock grid, to
a real ``fts_controller --ros-args --params-file config/enu_helix.yaml -p use_sim_time:=false
-p dt:=0.001 -p sampling:=timer`` process (the DDS environment of bench/ros_common.py, a
fresh random domain, a namespace of its own). The states are those of the offline closed
loop of the same law at Δt = 1 ms; the odometry is serialized before the run and the
windows once the run's wall-clock start is chosen. The controller ticks on its own grid
(t_0 = its first tick) and answers each tick from the newest odometry predicted to t_k. The
headline is the node's own ``processing_p50_us``/``processing_p99_us`` on /diagnostics (from
the law call to the force's publication, over its last 1000 samples: the last second), from
its last report of the measured window; the details keep the median and the worst of all its
reports in the window (each over the second before it). From the DDS stamps of every
WrenchStamped the probe also takes, per tick, the force's write (``source_timestamp``) −
t_k (``tick_to_write``: the timer's lateness, the take of the queued odometry, the prediction
and the law) and counts the ticks answered (the stamps on the controller's grid, failsafe
outputs left out) against the ticks the measured window holds. Baseline: the same controller
with ``sampling: odometry`` under the probe of bench/ros_latency.py at 1 kHz, in the same
run (``processing``, answered share, CPU; for ``tick_to_write`` its odom_k sent → force_k
written). The first second is warm-up; CPU share is utime + stime from /proc/<pid>/stat over
the measured window, in per cent of one core.

Limits: the target is p99 ≤ 0.5 ms at 1 kHz. Before the reference-track fix (the track never
forgot the points behind a timer controller's ticks: full at 10 000 points it dropped every
new window, re-sorting all 10 000 on each, and the run ended in the 'no reference'
failsafe) and the /diagnostics rate limit (each tick gap flipped the status between a gap's
WARN and OK, each flip published at once), three runs on 2026-12-15 (other processes busy
0.4-0.95 cores) gave a p99 of 0.44-2.5 ms with 35-63 % of the ticks answered. After both,
three runs on the same day, the machine otherwise idle: p50/p99 241/432, 198/428 and (after
the review fixes of the same day) 225/409 µs (odometry mode 203/411, 208/372, 219/371 µs),
81-85 % of the ticks answered at 101-102 % of a core: the target is met, but a
1 kHz timer beside 1 kHz odometry saturates the controller's core, and rclpy's timer skips
the periods it missed. cProfile (6 s, before the fixes): half of the controller's time is
rclpy's executor rebuilding its wait set (``_wait_for_ready_callbacks``), woken twice per
millisecond (the timer and the odometry); ``on_tick`` a third. The processing figure runs
from the law call to the publication, so its tail is mostly the process preempted. Not
done: odometry below the tick rate (one wake-up per tick fewer), a wait set kept between
waits (no public rclpy API). On 2026-12-22, on the AMD machine of these figures, the timer
answered 73 % of its ticks at 103 % of a core, with a p99 of 230 µs (the
medians of 3 runs in the table).

Run alone: ``python bench/ros_latency_timer.py [--quick]`` prints the figures as JSON;
``python bench/ros_latency_timer.py --rate 1000 --seconds 10`` one timer-mode measurement.
"""

from __future__ import annotations

import argparse
import collections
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
    shm_transport,
)
import ros_latency
from ros_latency import (
    _number,
    closed_loop,
    PREVIEW_POINTS,
    stats,
    take_in_batches,
    WARMUP_S,
    window_starts,
)

NAME = 'ros_latency_timer'
TITLE = ('Controller processing, timer mode: fts_controller sampling on its own 1 kHz wall '
         'timer, 1 kHz wall-stamped odometry, against odometry sampling')
COMMAND = 'bash .ci/dev bench --only ros_latency_timer'
SCRIPT = Path(__file__).resolve()
DRAIN_S = 0.3      # s after the last odometry, before the probe stops listening
START_DELAY = 4.0  # s from choosing the wall-clock start to the first odometry (serializing)
MATCH_TIMEOUT = 30.0
REPEATS = 3        # timer and odometry runs, alternated; medians


def controller_command(rate: float) -> list[str]:
    """Return the command of this benchmark's fts_controller (timer sampling, Δt = 1/rate)."""
    return ros_latency.controller_command(rate) + ['-p', 'sampling:=timer']


def measure(rate: float, seconds: float) -> dict:
    """One probe run against a timer-sampling fts_controller on a fresh domain."""
    argv = controller_command(rate)
    result = probe_run(argv + ['-r', '__ns:={namespace}'],
                       [sys.executable, str(SCRIPT), '--role', 'probe', '--rate', f'{rate:g}',
                        '--seconds', f'{seconds:g}', '--namespace', '{namespace}',
                        '--target-pid', '{pid}'],
                       'the controller', seconds + WARMUP_S + MATCH_TIMEOUT + 60.0,
                       'dftc_latency_timer_')
    result.update(command=quoted(argv))
    return result


def run(quick: bool = False) -> list[Figure]:
    rate, seconds, repeats = (1000, 3.0, 1) if quick else (1000, 10.0, REPEATS)
    timer, odometry = [], []
    for _ in range(repeats):               # alternated, so both see the same machine load
        timer.append(measure(rate, seconds))
        odometry.append(ros_latency.measure(rate, seconds, 'controller'))

    def median(values):
        values = [v for v in values if isinstance(v, (int, float)) and v == v]
        return float(np.median(values)) if values else float('nan')

    def node_figure(run, key):
        return _number(run['diagnostics'].get(key), float('nan'))

    processing = {q: [node_figure(r, f'processing_p{q}_us') for r in timer] for q in (50, 99)}
    base = {q: [node_figure(r, f'processing_p{q}_us') for r in odometry] for q in (50, 99)}
    share = [100 * r['answered'] / r['expected'] for r in timer]
    base_share = [100 * r['answered'] / r['sent'] for r in odometry]
    details = {
        'rate_hz': rate, 'seconds': seconds, 'repeats': repeats,
        'odometry_rate_hz': rate, 'odometry_stamps': 'wall clock (the send deadline)',
        'preview_points': PREVIEW_POINTS,
        'processing_p50_us_runs': processing[50], 'processing_p99_us_runs': processing[99],
        # over every /diagnostics report of the window, each over the second before it
        'processing_p99_us_median_of_reports': [r['processing_p99_reports']['median']
                                                for r in timer],
        'processing_p99_us_worst_report': [r['processing_p99_reports']['max'] for r in timer],
        'odometry_mode_processing_p99_us_runs': base[99],
        'ticks_expected': [r['expected'] for r in timer],
        'ticks_answered': [r['answered'] for r in timer],
        'answered_pct_runs': [round(s, 2) for s in share],
        'tick_to_write_p50_us': [round(r['tick_to_write']['p50']) for r in timer],
        'tick_to_write_p99_us': [round(r['tick_to_write']['p99']) for r in timer],
        'tick_interval_p99_ms': [round(r['tick_interval_ms']['p99'], 2) for r in timer],
        'cpu_pct_runs': [round(r['cpu_target_pct'], 1) for r in timer],
        'odometry_mode_cpu_pct_runs': [round(r['cpu_target_pct'], 1) for r in odometry],
        'probe_late_p99_us': [round(r['send_lateness']['p99']) for r in timer],
        'probe_late_max_us': [round(r['send_lateness']['max']) for r in timer],
        'failsafe_reports': [r['failsafe_reports'] for r in timer],
        'others_busy_cores': [round(r['others_busy_cores'], 2) for r in timer],
        'controller_status': timer[-1]['diagnostics'].get('message', ''),
        'reused_odometry': timer[-1]['diagnostics'].get('reused_odometry', ''),
        'shm_transport': timer[-1]['shm_transport'],
        'controller_command': timer[-1]['command'],
        'baseline_command': odometry[-1]['command']}
    write = [r['tick_to_write']['p99'] for r in timer]
    base_write = [r['write']['p99'] for r in odometry]
    median_of = f'median of {repeats}' if repeats > 1 else 'one run'
    return [
        Figure('timer_1khz_processing_p50', median(processing[50]), median(base[50]), 'µs',
               'lower', "fts_controller's processing_p50_us on /diagnostics, sampling: timer "
               f'at Δt = 1 ms (law call → force published, its last 1000 samples), {median_of}',
               'the same figure with sampling: odometry (bench/ros_latency.py probe, 1 kHz), '
               'alternated', '', COMMAND, dict(details)),
        Figure('timer_1khz_processing_p99', median(processing[99]), median(base[99]), 'µs',
               'lower', "fts_controller's processing_p99_us on /diagnostics, sampling: timer "
               f'at Δt = 1 ms, {median_of}', 'the same figure with sampling: odometry, '
               'alternated', 'p99 ≤ 0.5 ms at 1 kHz in timer mode too', COMMAND,
               dict(details)),
        Figure('timer_1khz_answered_share', median(share), median(base_share), '% of ticks',
               'higher', f'ticks answered by the law of those the measured window holds, '
               f'{median_of}', 'odometry mode: samples answered of those sent', '', COMMAND,
               dict(details)),
        Figure('timer_1khz_tick_to_write_p99', median(write), median(base_write), 'µs',
               'lower', 'the force of tick t_k written (DDS source_timestamp) − t_k, p99 over '
               f'the window, {median_of}', 'odometry mode: odom_k sent → force_k written, p99',
               '', COMMAND, dict(details)),
        Figure('timer_1khz_cpu_share', median(r['cpu_target_pct'] for r in timer),
               median(r['cpu_target_pct'] for r in odometry), '% of a core', 'lower',
               f'fts_controller CPU share, timer sampling at 1 kHz (utime + stime), '
               f'{median_of}', 'the same controller with sampling: odometry at 1 kHz',
               'reported', COMMAND, dict(details)),
    ]


# -- the probe ------------------------------------------------------------------------------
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
    from rclpy.serialization import deserialize_message, serialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    dt = 1.0 / args.rate
    dt_ns = dt_nanoseconds(dt)
    warmup = int(round(WARMUP_S * args.rate))
    total = warmup + int(round(args.seconds * args.rate))
    loop, trajectory, frame = closed_loop(dt, total + 1)
    states = [State(loop.position[k], loop.velocity[k]) for k in range(total)]
    previews = {k: trajectory.preview(k, dt, PREVIEW_POINTS) for k in window_starts(total)}
    del loop

    rclpy.init()
    node = rclpy.create_node('latency_timer_probe', namespace=args.namespace)
    odom_pub = node.create_publisher(Odometry, 'odom', qos.CONTROL)
    reference_pub = node.create_publisher(MultiDOFJointTrajectory, 'reference', qos.CONTROL)
    lateness = np.zeros(total, dtype=np.int64)  # of each odometry send after its deadline
    forces = []                                 # (stamp, source_timestamp) of each force
    reports = []                                # (wall ns, status values) of the controller
    state = {'taken': 0}
    sent_all = threading.Event()

    def snapshot():
        return time.process_time(), cpu_seconds(args.target_pid), time.time_ns(), machine_ticks()

    def on_force(data, info):
        state['taken'] += 1
        forces.append((header_stamp_ns(data), info['source_timestamp']))

    def on_diagnostics(data):
        state['taken'] += 1
        reports.append((time.time_ns(), data))   # decoded after the run: the probe stays light

    force_sub = node.create_subscription(WrenchStamped, 'force_setpoint', on_force,
                                         qos.CONTROL, raw=True)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, qos.DIAGNOSTICS,
                             raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        deadline = time.monotonic() + MATCH_TIMEOUT
        while (odom_pub.get_subscription_count() < 1 or force_sub.get_publisher_count() < 1
               or reference_pub.get_subscription_count() < 1):
            if time.monotonic() > deadline:
                print('probe: the controller did not match', file=sys.stderr)
                return 1
            executor.spin_once(timeout_sec=0.01)
        shm = shm_transport()
        # the wall-clock grid of the run: odometry k stamped (and sent at) t0 + k·Δt
        t0_wall = (time.time_ns() // dt_ns + 1) * dt_ns + round(START_DELAY * 1e9)
        t0_mono = time.monotonic_ns() + (t0_wall - time.time_ns())
        odoms = [serialize_message(conversions.state_to_odometry(
            states[k], t0_wall + k * dt_ns, frame, 'base_link')) for k in range(total)]
        references = {k: serialize_message(conversions.preview_to_trajectory(
            p, t0_wall + k * dt_ns, dt_ns, frame)) for k, p in previews.items()}
        gc.collect()
        if t0_mono < time.monotonic_ns():
            print(f'probe: serializing took longer than {START_DELAY:g} s', file=sys.stderr)
            return 1
        reference_pub.publish(references[0])

        def send():
            """odom_k at t0 + k·Δt; half a period later, when due, the window from t_{k+1}."""
            for k in range(total):
                for j, due in ((0, t0_mono + k * dt_ns), (1, t0_mono + k * dt_ns + dt_ns // 2)):
                    wait = due - time.monotonic_ns()
                    if wait > 0:
                        time.sleep(wait * 1e-9)
                    if j == 0:
                        if k == warmup:
                            state['cpu'] = snapshot()
                        lateness[k] = time.monotonic_ns() - due
                        odom_pub.publish(odoms[k])
                    elif k + 1 in references:
                        reference_pub.publish(references[k + 1])
            state['cpu_end'] = snapshot()
            sent_all.set()

        sender = threading.Thread(target=send, daemon=True)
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
    # the measured window on the nominal grid, wall ns (a late sender does not stretch it)
    begin, finish = t0_wall + warmup * dt_ns, t0_wall + total * dt_ns
    # the controller's grid: the residue mod Δt most of its force stamps share (a failsafe
    # output is stamped with the node clock's now, off that grid)
    residues = collections.Counter(s % dt_ns for s, _ in forces)
    residue = residues.most_common(1)[0][0] if residues else 0
    answers = {}
    for stamp, written in forces:
        if stamp % dt_ns == residue and begin <= stamp < finish and stamp not in answers:
            answers[stamp] = written
    stamps = np.array(sorted(answers), dtype=np.int64)
    first = begin + (residue - begin) % dt_ns           # the first tick of the window
    expected = len(range(first, finish, dt_ns))
    to_write = np.array([answers[s] - s for s in stamps], dtype=np.int64)
    inside = []
    for wall, data in reports:
        if begin <= wall <= finish:
            for status in deserialize_message(data, DiagnosticArray).status:
                if status.name.startswith(args.namespace + '/'):  # this run's controller
                    inside.append({'message': status.message,
                                   **{v.key: v.value for v in status.values}})
    p99s = [float(v['processing_p99_us']) for v in inside if 'processing_p99_us' in v]
    print(json.dumps({
        'rate_hz': args.rate, 'sent': total - warmup, 'expected': expected,
        'answered': int(stamps.size), 'forces': len(forces),
        'off_grid_forces': int(sum(n for r, n in residues.items() if r != residue)),
        'tick_to_write': stats(to_write),
        'tick_interval_ms': {k: v * 1e-3 for k, v in stats(np.diff(stamps)).items()},
        'send_lateness': stats(lateness[warmup:]),
        'cpu_target_pct': 100 * (cpu_end[1] - cpu_start[1]) / window,
        'cpu_probe_pct': 100 * (cpu_end[0] - cpu_start[0]) / window,
        'machine_busy_cores': busy, 'others_busy_cores': busy - ours,
        'shm_transport': shm, 'window_s': window,
        'reports_in_window': len(inside),
        'failsafe_reports': sum('failsafe' in v['message'] for v in inside),
        'processing_p99_reports': {'median': float(np.median(p99s)) if p99s else None,
                                   'max': max(p99s) if p99s else None},
        'diagnostics': inside[-1] if inside else {}}), flush=True)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--role', choices=('probe',), help='(internal) the probe process')
    ap.add_argument('--rate', type=float, help='odometry and tick rate, Hz (one measurement)')
    ap.add_argument('--seconds', type=float, default=10.0)
    ap.add_argument('--namespace', default='/', help='(internal) of the probe and target')
    ap.add_argument('--target-pid', type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument('--quick', action='store_true')
    args = ap.parse_args(argv)
    if args.role == 'probe':
        return probe_main(args)
    if args.rate:
        print(json.dumps(measure(args.rate, args.seconds), indent=2, ensure_ascii=False))
        return 0
    print(json.dumps([f.as_json() for f in run(args.quick)], indent=2, ensure_ascii=False))
    return 0


if __name__ == '__main__':
    sys.exit(main())
