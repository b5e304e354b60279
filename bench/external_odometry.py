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
fts_controller in timer sampling next to an odometry source that is not ours: a mocap-like run.

The source is a vehicle the law was not designed for: a point mass whose applied force lags
the commanded one (first order, ``--lag`` s, as an attitude loop makes a thrust vector), with
linear drag, integrated at 1 kHz here; it publishes nav_msgs/Odometry at ``--rate`` Hz with
wall-clock stamps (the time of the sample) and up to ``--jitter`` s of publication jitter,
frame ``odom``/``base_link`` (ENU, REP-103/105), like a motion-capture bridge. It takes
``accel_setpoint`` (a = F/m + g) as its command, as an autopilot would. The controller is
started as a user would: ``fts_controller --ros-args -p sampling:=timer`` and nothing else
(defaults: Δt = 0.01 s, the paper's gains, ENU gravity); the reference is a hover setpoint
``--offset`` m away from the start, published by this script with wall-clock stamps.

Measured: the share of the controller's ticks that produced a force, whether all were finite,
the hover error after ``--seconds`` and its largest value after the first 5 s, and the
controller's ERROR statuses on /diagnostics. ``--busy N`` runs N busy processes beside it at
the same priority (the load test of issue 19: one a core).

    python bench/external_odometry.py --seconds 12            # prints the figures as JSON
    python bench/external_odometry.py --seconds 60 --busy 2   # the load test
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import random
import subprocess
import sys
import threading
import time

import numpy as np

NAME = 'external_odometry'
TITLE = 'fts_controller (timer sampling) on a lagged, draggy vehicle with mocap-like odometry'
COMMAND = 'python bench/external_odometry.py --seconds 12'


class Vehicle:
    """The vehicle: a lagged acceleration command, drag, integrated at 1 ms (locked)."""

    def __init__(self, lag: float, drag: float, start):
        self.lag, self.drag = lag, drag
        self.position, self.velocity = np.array(start, dtype=float), np.zeros(3)
        self.applied = np.zeros(3)          # the kinematic acceleration it really makes
        self.command = np.zeros(3)          # a = F/m + g: hover until the first setpoint
        self.lock = threading.Lock()

    def step(self, h: float) -> None:
        with self.lock:
            self.applied += (self.command - self.applied) * (h / self.lag)
            accel = self.applied - self.drag * self.velocity
            self.position += h * self.velocity + 0.5 * h * h * accel
            self.velocity += h * accel

    def sample(self):
        with self.lock:
            return self.position.copy(), self.velocity.copy()


def fly(seconds: float, rate: float, jitter: float, lag: float, drag: float, offset: float,
        domain: int, busy: int = 0) -> dict:
    from dftc_ros.core.trajectory import Hover
    from dftc_ros.ros import conversions as cv
    from dftc_ros.ros import qos
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    # the load: busy processes at the controller's (default) priority, started first
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(busy)]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    exe = Path(sys.prefix) / 'lib' / 'dftc_ros' / 'fts_controller'
    log = open(os.environ.get('DFTC_EXTERNAL_LOG', os.devnull), 'wb')
    controller = subprocess.Popen([str(exe), '--ros-args', '-p', 'sampling:=timer'], env=env,
                                  stdout=log, stderr=subprocess.STDOUT)
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('mocap_bridge', context=context)
    odom_pub = node.create_publisher(Odometry, 'odom', qos.CONTROL)
    ref_pub = node.create_publisher(MultiDOFJointTrajectory, 'reference', qos.CONTROL)
    forces, accels = [], []
    node.create_subscription(WrenchStamped, 'force_setpoint', forces.append, qos.CONTROL)
    setpoint = np.array([0.0, 0.0, 1.0])
    vehicle = Vehicle(lag, drag, setpoint + [offset, 0.0, 0.0])

    def on_accel(msg):
        accels.append(msg)
        with vehicle.lock:
            vehicle.command = np.array([msg.vector.x, msg.vector.y, msg.vector.z])
    node.create_subscription(Vector3Stamped, 'accel_setpoint', on_accel, qos.CONTROL)
    errors = []                       # the controller's ERROR statuses on /diagnostics
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda msg: errors.extend(
        s.message for s in msg.status if s.name.endswith('FTS law') and s.level == b'\x02'),
        qos.DIAGNOSTICS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    done = threading.Event()

    def spin():                       # bounded waits: it ends when asked, whatever rclpy does
        while not done.is_set() and context.ok():
            try:
                executor.spin_once(timeout_sec=0.05)
            except Exception:         # noqa: BLE001 - a shutdown race ends the thread
                break
    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 30.0
        while not (odom_pub.get_subscription_count() and ref_pub.get_subscription_count()):
            if time.monotonic() > deadline or controller.poll() is not None:
                raise RuntimeError('fts_controller did not come up')
            time.sleep(0.02)
        now = time.time_ns()
        dt_ns = 10_000_000
        # the hover setpoint from now for the whole run, stamped on the wall clock
        points = Hover(tuple(setpoint)).preview(0, 0.01, int(seconds * 100) + 200)
        ref_pub.publish(cv.preview_to_trajectory(points, now, dt_ns, 'odom'))
        stop = threading.Event()

        def physics():
            last = time.monotonic()
            while not stop.is_set():
                time.sleep(0.001)
                t = time.monotonic()
                vehicle.step(min(t - last, 0.01))
                last = t
        threading.Thread(target=physics, daemon=True).start()
        rng = random.Random(1)
        started = time.monotonic()
        first_force = len(forces)
        next_sample = started
        worst = 0.0                   # the largest hover error after the first 5 s
        while time.monotonic() - started < seconds:
            next_sample += 1.0 / rate
            time.sleep(max(0.0, next_sample - time.monotonic()))
            position, velocity = vehicle.sample()
            if time.monotonic() - started >= 5.0:
                worst = max(worst, float(np.linalg.norm(position - setpoint)))
            stamp = time.time_ns()
            time.sleep(rng.uniform(0.0, jitter))          # the bridge's own delay
            state = type('S', (), {'position': position, 'velocity': velocity})
            odom_pub.publish(cv.state_to_odometry(state, stamp, 'odom', 'base_link'))
        stop.set()
        elapsed = time.monotonic() - started
        error = float(np.linalg.norm(vehicle.sample()[0] - setpoint))
        got = [cv.wrench_to_force(f) for f in forces[first_force:]]
        return {'seconds': elapsed, 'ticks_expected': int(elapsed / 0.01),
                'forces': len(got), 'finite': bool(all(np.isfinite(f).all() for f in got)),
                'force_share': len(got) / max(1, int(elapsed / 0.01)),
                'hover_error_m': error, 'odometry_rate_hz': rate, 'jitter_s': jitter,
                'lag_s': lag, 'drag_per_s': drag, 'start_offset_m': offset,
                'accel_setpoints': len(accels), 'busy_processes': busy,
                'max_error_after_5s_m': worst, 'controller_errors': len(errors),
                'first_error': errors[0] if errors else ''}
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
        done.set()
        spinner.join(5.0)
        # this participant goes before the controller's: destroyed while Fast DDS reported
        # the controller's participant leaving, it hung for good in a fresh-clone run here
        # (DomainParticipant::set_listener waiting on the discovery callback)
        executor.shutdown(timeout_sec=1.0)
        if not spinner.is_alive():
            node.destroy_node()
            context.try_shutdown()
        controller.terminate()
        try:
            controller.wait(5.0)
        except subprocess.TimeoutExpired:
            controller.kill()
            controller.wait()


def run(quick: bool):
    """Figures for bench/run_all.py."""
    from common import Figure
    from dftc_ros.sim.domain import free_domain_id
    seconds = 6.0 if quick else 12.0
    result = fly(seconds, 100.0, 0.002, 0.05, 0.1, 0.5, free_domain_id())
    # the load test (issue 19): as many busy processes as cores, at the controller's priority,
    # for 60 s; against the same vehicle without the load, in this run
    cores = os.cpu_count() or 1
    plain = fly(20.0 if quick else 60.0, 100.0, 0.002, 0.05, 0.1, 0.5, free_domain_id())
    loaded = fly(20.0 if quick else 60.0, 100.0, 0.002, 0.05, 0.1, 0.5, free_domain_id(),
                 busy=cores)
    return [Figure('external_odometry_hover_error', result['hover_error_m'] * 100,
                   result['start_offset_m'] * 100, 'cm', 'lower',
                   f'timer sampling: hover error after {result["seconds"]:.0f} s on a lagged, '
                   'draggy vehicle with 100 Hz wall-clock odometry',
                   'the error at the start (the same run)',
                   '≤ 2 cm after 10 s, forces for ≥ 95 % of ticks, all finite',
                   'bash .ci/dev bench --only external_odometry', result),
            Figure('external_odometry_loaded_max_error', loaded['max_error_after_5s_m'] * 100,
                   plain['max_error_after_5s_m'] * 100, 'cm', 'lower',
                   f'the same vehicle beside {cores} busy processes (one a core, the '
                   f'controller\'s priority) for {loaded["seconds"]:.0f} s: the largest hover '
                   f'error after 5 s; {loaded["controller_errors"]} ERROR statuses of the '
                   'controller', 'the same run without the load',
                   'hover within 5 cm for 60 s, no ERROR loop',
                   'bash .ci/dev bench --only external_odometry',
                   loaded | {f'unloaded_{k}': plain[k] for k in (
                       'max_error_after_5s_m', 'controller_errors', 'force_share')})]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.lstrip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=12.0)
    parser.add_argument('--rate', type=float, default=100.0, help='odometry rate, Hz')
    parser.add_argument('--jitter', type=float, default=0.002, help='publication jitter, s')
    parser.add_argument('--lag', type=float, default=0.05, help='force lag, s')
    parser.add_argument('--drag', type=float, default=0.1, help='linear drag, 1/s')
    parser.add_argument('--offset', type=float, default=0.5, help='start off the setpoint, m')
    parser.add_argument('--busy', type=int, default=0,
                        help='busy processes beside the controller (the load test: one a core)')
    parser.add_argument('--domain', type=int, default=None)
    args = parser.parse_args(argv)
    if args.domain is None:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        from dftc_ros.sim.domain import free_domain_id
        args.domain = free_domain_id()
    print(json.dumps(fly(args.seconds, args.rate, args.jitter, args.lag, args.drag,
                         args.offset, args.domain, args.busy), indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
