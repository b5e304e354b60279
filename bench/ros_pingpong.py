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
ROS ceiling: a minimal two-process rclpy ping-pong of Odometry out, WrenchStamped back.

Two bare processes, no dftc_ros node code: ``ping`` publishes nav_msgs/Odometry on ``odom``
stamped k·Δt (Δt = 10 ms) and publishes k+1 from the callback that receives the
geometry_msgs/WrenchStamped answer stamped k; ``pong`` answers every Odometry with a
WrenchStamped carrying its stamp. Both spin rclpy's SingleThreadedExecutor, as the nodes'
``run_node`` does, with the nodes' QoS (``qos.CONTROL``: reliable, keep last 100), and reuse
one message each. Each pair starts on a fresh random domain (localhost discovery) in a
namespace of its own, waits for its endpoints to match, runs 500 round trips of warm-up, then
times N round trips from the first answer to the last. The ceiling of issue 5 target 3 runs in
the DDS environment of dftc_sim runs (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``,
``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``, dftc_sim's discovery profile); the second row unsets
``FASTDDS_BUILTIN_TRANSPORTS``. For the LOCALHOST range rmw_fastrtps replaces the built-in
transports with its own shared memory + UDPv4 pair, so both rows (and dftc_sim runs) move their
data through shared memory: ``shm_transport`` records what each run really used (Fast DDS
segments mapped by ping). The two rows alternate, medians of 5. A round trip not answered
within 0.25 s is re-sent (as the lockstep plant does) and counted.

Run alone: ``python bench/ros_pingpong.py [--round-trips 5000] [--transport default]``
prints one measurement as JSON; ``python bench/ros_pingpong.py --figures [--quick]`` the
figures.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import statistics
import sys
import tempfile
import time

from common import Figure
from ros_common import (
    busy_cores,
    Child,
    cpu_seconds,
    isolated_env,
    last_json,
    machine_ticks,
    shm_transport,
    stop_all,
    UDP,
    unique_namespace,
    wall_ns,
)

NAME = 'ros_pingpong'
TITLE = ('ROS ceiling: two-process rclpy ping-pong (Odometry out, WrenchStamped back) in '
         "dftc_sim's DDS environment and with Fast DDS default transports")
COMMAND = 'bash .ci/dev bench --only ros_pingpong'
SCRIPT = Path(__file__).resolve()
DT_NS = 10_000_000
RESEND_PERIOD = 0.25  # s
MATCH_TIMEOUT = 30.0  # s


def measure(round_trips: int = 5000, warmup: int = 500, transport: str | None = UDP,
            timeout: float = 120.0, recorded: bool = False) -> dict:
    """
    One ping-pong on a fresh domain; ping's result (rates, percentiles, CPU, start-up).

    ``startup_s`` is the time from launching the two processes to the first answer: the
    floor of any two-process rclpy start-up on this machine. With ``recorded``, a third
    process records both topics into a bag with dftc_sim's own recorder
    (``dftc_ros.sim.recorder``: raw subscriptions drained every 5 ms), and ping starts once
    it has matched.
    """
    env = isolated_env(transport)
    namespace = unique_namespace()
    children = []
    with tempfile.TemporaryDirectory(prefix='dftc_pingpong_') as tmp:
        try:
            launch = wall_ns()
            pong = Child([sys.executable, str(SCRIPT), '--role', 'pong',
                          '--namespace', namespace], env, Path(tmp) / 'pong.log')
            children.append(pong)
            if recorded:
                children.append(Child([sys.executable, str(SCRIPT), '--role', 'recorder',
                                       '--namespace', namespace,
                                       '--bag', str(Path(tmp) / 'bag')],
                                      env, Path(tmp) / 'recorder.log'))
            ping = Child([sys.executable, str(SCRIPT), '--role', 'ping',
                          '--namespace', namespace, '--round-trips', str(round_trips),
                          '--warmup', str(warmup), '--readers', str(2 if recorded else 1),
                          '--launch-ns', str(launch), '--peer-pid', str(pong.pid)],
                         env, Path(tmp) / 'ping.log')
            children.append(ping)
            code = ping.wait(timeout)
            if code != 0:
                raise RuntimeError(f'ping exited with {code}:\n{ping.tail()}\npong:\n'
                                   f'{pong.tail()}')
            result = last_json(ping)
        finally:
            stop_all(children)
    result['FASTDDS_BUILTIN_TRANSPORTS'] = transport or '(unset)'
    result['domain_id'] = int(env['ROS_DOMAIN_ID'])
    result['namespace'] = namespace
    return result


def run(quick: bool = False) -> list[Figure]:
    repeats, trips = (1, 2000) if quick else (5, 5000)
    loop_env, default = [], []
    for _ in range(repeats):  # interleaved: a slow phase of the machine hits both
        loop_env.append(measure(round_trips=trips, transport=UDP))
        default.append(measure(round_trips=trips, transport=None))
    rate = {'loop_env': statistics.median(r['round_trips_per_s'] for r in loop_env),
            'default': statistics.median(r['round_trips_per_s'] for r in default)}

    def details(runs):
        mid = sorted(runs, key=lambda r: r['round_trips_per_s'])[len(runs) // 2]
        return {'round_trips': trips, 'repeats': repeats,
                'rates_per_s': [round(r['round_trips_per_s']) for r in runs],
                'rtt_p50_us': mid['rtt_p50_us'], 'rtt_p99_us': mid['rtt_p99_us'],
                'resends': sum(r['resends'] for r in runs),
                'cpu_ping_per_s': mid['cpu_ping'], 'cpu_pong_per_s': mid['cpu_pong'],
                'startup_s': mid['startup_s'], 'executor': 'SingleThreadedExecutor',
                'FASTDDS_BUILTIN_TRANSPORTS': mid['FASTDDS_BUILTIN_TRANSPORTS'],
                'shm_transport': sorted({r['shm_transport'] for r in runs}),
                'others_busy_cores': [r['others_busy_cores'] for r in runs]}

    return [
        Figure('ros_pingpong_ceiling', rate['loop_env'], rate['default'], 'round trips/s',
               'higher', f"ping-pong in dftc_sim's DDS environment (LOCALHOST, "
               f'FASTDDS_BUILTIN_TRANSPORTS=UDPv4): the ceiling of target 3, median of '
               f'{repeats}', 'the same ping-pong with FASTDDS_BUILTIN_TRANSPORTS unset', '',
               COMMAND, details(loop_env)),
        Figure('ros_pingpong_fastdds_defaults', rate['default'], rate['loop_env'],
               'round trips/s', 'higher',
               f'ping-pong with FASTDDS_BUILTIN_TRANSPORTS unset (Fast DDS defaults), median of '
               f'{repeats}', "the same ping-pong in dftc_sim's DDS environment", '', COMMAND,
               details(default)),
    ]


# -- the two processes ----------------------------------------------------------------------
def ping_main(args) -> int:
    from dftc_ros.ros import qos
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.task import Future

    rclpy.init()
    node = rclpy.create_node('pingpong_ping', namespace=args.namespace)
    total = args.warmup + args.round_trips
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = 'odom', 'base_link'
    odom.pose.pose.orientation.w = 1.0
    answers = []          # perf_counter_ns of each answer k = 0 ... total-1
    state = {'k': 0, 'sent': time.monotonic(), 'resends': 0, 'first_answer_ns': None,
             'started': False}
    done = Future()
    pub = node.create_publisher(Odometry, 'odom', qos.CONTROL)

    def send(k):
        odom.header.stamp.sec, odom.header.stamp.nanosec = divmod(k * DT_NS, 1_000_000_000)
        odom.pose.pose.position.x = 1e-3 * k
        odom.twist.twist.linear.y = -1e-3 * k
        state['sent'] = time.monotonic()
        pub.publish(odom)

    def on_force(msg):
        k = state['k']
        if msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec != k * DT_NS:
            return  # the answer to a re-sent sample
        answers.append(time.perf_counter_ns())
        if k == 0:
            state['first_answer_ns'] = wall_ns()
        if k == args.warmup:
            state['cpu'] = (time.process_time(), cpu_seconds(args.peer_pid), machine_ticks())
        k += 1
        state['k'] = k
        if k == total:
            state['cpu_end'] = (time.process_time(), cpu_seconds(args.peer_pid), machine_ticks())
            done.set_result(True)
        else:
            send(k)

    def on_resend():
        if state['started'] and not done.done() and \
                time.monotonic() - state['sent'] > RESEND_PERIOD:
            if state['k'] >= args.warmup:
                state['resends'] += 1
            send(state['k'])

    sub = node.create_subscription(WrenchStamped, 'force_setpoint', on_force, qos.CONTROL)
    node.create_timer(RESEND_PERIOD / 5, on_resend)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        deadline = time.monotonic() + MATCH_TIMEOUT
        while pub.get_subscription_count() < args.readers or sub.get_publisher_count() < 1:
            if time.monotonic() > deadline:
                print('ping: no pong matched', file=sys.stderr)
                return 1
            executor.spin_once(timeout_sec=0.01)
        matched_ns = wall_ns()
        shm = shm_transport()
        state['started'] = True
        send(0)
        executor.spin_until_future_complete(done, timeout_sec=args.timeout)
        if not done.done():
            print(f'ping: only {state["k"]} of {total} answers', file=sys.stderr)
            return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    measured = answers[args.warmup:]
    seconds = (measured[-1] - measured[0]) * 1e-9
    trips = len(measured) - 1
    rtt = sorted(b - a for a, b in zip(measured, measured[1:]))
    cpu_ping = (state['cpu_end'][0] - state['cpu'][0]) / seconds
    cpu_pong = (state['cpu_end'][1] - state['cpu'][1]) / seconds
    busy = busy_cores(state['cpu'][2], state['cpu_end'][2])
    print(json.dumps({
        'round_trips': trips, 'seconds': seconds, 'round_trips_per_s': trips / seconds,
        'rtt_p50_us': rtt[len(rtt) // 2] * 1e-3,
        'rtt_p99_us': rtt[min(len(rtt) - 1, int(0.99 * len(rtt)))] * 1e-3,
        'resends': state['resends'], 'cpu_ping': round(cpu_ping, 3),
        'cpu_pong': round(cpu_pong, 3), 'machine_busy_cores': round(busy, 2),
        'others_busy_cores': round(busy - cpu_ping - cpu_pong, 2), 'shm_transport': shm,
        'matched_s': (matched_ns - args.launch_ns) * 1e-9,
        'startup_s': (state['first_answer_ns'] - args.launch_ns) * 1e-9}), flush=True)
    return 0


def pong_main(args) -> int:
    from dftc_ros.ros import qos
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node('pingpong_pong', namespace=args.namespace)
    wrench = WrenchStamped()
    wrench.header.frame_id = 'odom'
    pub = node.create_publisher(WrenchStamped, 'force_setpoint', qos.CONTROL)

    def on_odom(msg):
        wrench.header.stamp = msg.header.stamp
        force = wrench.wrench.force
        force.x, force.y, force.z = -msg.pose.pose.position.x, msg.twist.twist.linear.y, 39.24
        pub.publish(wrench)

    node.create_subscription(Odometry, 'odom', on_odom, qos.CONTROL)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def recorder_main(args) -> int:
    """Record odom and force_setpoint as dftc_sim does, until SIGINT/SIGTERM."""
    import signal
    import threading

    from dftc_ros.ros import qos
    from dftc_ros.sim.orchestrate import recorded_topics
    from dftc_ros.sim.recorder import BagRecorder, spin_recording
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node('pingpong_recorder', namespace=args.namespace)
    topics = [t for t in recorded_topics(args.namespace)
              if t.name.endswith(('/odom', '/force_setpoint'))]
    recorder = BagRecorder(node, args.bag, topics, lambda topic: qos.RECORDER)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        spin_recording(executor, recorder, stop)
    finally:
        recorder.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--role', choices=('ping', 'pong', 'recorder'),
                    help='(internal) one of the processes')
    ap.add_argument('--readers', type=int, default=1, help=argparse.SUPPRESS)
    ap.add_argument('--bag', help=argparse.SUPPRESS)
    ap.add_argument('--recorded', action='store_true',
                    help='a third process records both topics as dftc_sim does')
    ap.add_argument('--namespace', default='/', help='(internal) of the two nodes')
    ap.add_argument('--round-trips', type=int, default=5000)
    ap.add_argument('--warmup', type=int, default=500)
    ap.add_argument('--transport', choices=('UDPv4', 'default'), default='UDPv4')
    ap.add_argument('--figures', action='store_true', help='run() of run_all.py, as JSON')
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--timeout', type=float, default=120.0)
    ap.add_argument('--launch-ns', type=int, default=0, help=argparse.SUPPRESS)
    ap.add_argument('--peer-pid', type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.role == 'ping':
        return ping_main(args)
    if args.role == 'pong':
        return pong_main(args)
    if args.role == 'recorder':
        return recorder_main(args)
    if args.figures:
        print(json.dumps([f.as_json() for f in run(args.quick)], indent=2))
        return 0
    print(json.dumps(measure(args.round_trips, args.warmup,
                             None if args.transport == 'default' else UDP, args.timeout,
                             args.recorded), indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
