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
CDR codec: the nodes' messages through dftc_ros.ros.wire (rosbags) against rclpy's objects.

Ours: ``wire.decode`` of the CDR bytes of a nav_msgs/Odometry, a geometry_msgs/WrenchStamped
and a 50-point trajectory_msgs/MultiDOFJointTrajectory window (what the controller and the
plant take from odom, force_setpoint and reference), and ``wire.preview_to_trajectory_cdr``
(what the trajectory publisher builds and publishes). Baseline: what rclpy does for the same
message without wire: ``rclpy.serialization.deserialize_message`` into its message classes
(the work of a typed subscription's take) and ``serialize_message`` of the message that
``conversions.preview_to_trajectory`` builds (the work of a typed publish). Inputs: 200
messages of the paper's helix and random states, the same bytes for both; every call timed on
its own, taking turns in blocks of 20 (common.per_call_ns); p50 of the calls.

Run alone: ``python bench/cdr_codec.py [--quick]`` prints the figures as JSON.
"""

from __future__ import annotations

import random

from common import Figure, per_call_ns, percentile, print_figures

NAME = 'cdr_codec'
TITLE = ("CDR codec: the hot topics through dftc_ros.ros.wire (rosbags' codec) against "
         "rclpy's message objects")
COMMAND = 'bash .ci/dev bench --only cdr_codec'
WINDOW = 50  # points per reference message, preview_points of config/*.yaml
DT_NS = 10_000_000


def run(quick: bool = False) -> list[Figure]:
    from dftc_ros.core.model import State
    from dftc_ros.core.settings import TrajectorySettings
    from dftc_ros.core.trajectory import trajectory_from
    from dftc_ros.ros import conversions, wire
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    rng = random.Random(7)

    def vector(scale):
        return tuple(rng.uniform(-scale, scale) for _ in range(3))

    count = 50 if quick else 200
    helix = trajectory_from(TrajectorySettings())
    windows = [(helix.preview(k, DT_NS * 1e-9, WINDOW), k * DT_NS)
               for k in range(0, 25 * count, 25)]
    odoms = [(serialize_message(conversions.state_to_odometry(
        State(vector(5.0), vector(2.0)), k * DT_NS, 'odom', 'base_link')),)
        for k in range(count)]
    wrenches = [(serialize_message(conversions.force_to_wrench(vector(50.0), k * DT_NS,
                                                               'odom')),)
                for k in range(count)]
    references = [(serialize_message(conversions.preview_to_trajectory(
        points, start, DT_NS, 'odom')),) for points, start in windows]
    builds = [(points, start, DT_NS, 'odom') for points, start in windows]
    cases = {
        'odometry_decode': (odoms, lambda d: wire.decode(d, wire.ODOMETRY),
                            lambda d: deserialize_message(d, Odometry),
                            'take an Odometry (odom, in fts_controller)'),
        'wrench_decode': (wrenches, lambda d: wire.decode(d, wire.WRENCH_STAMPED),
                          lambda d: deserialize_message(d, WrenchStamped),
                          'take a WrenchStamped (force_setpoint, in lgvi_plant)'),
        'reference_decode': (references, lambda d: wire.decode(d, wire.TRAJECTORY),
                             lambda d: deserialize_message(d, MultiDOFJointTrajectory),
                             f'take a {WINDOW}-point reference window (in fts_controller)'),
        'reference_build': (builds, wire.preview_to_trajectory_cdr,
                            lambda *a: serialize_message(conversions.preview_to_trajectory(*a)),
                            f'build and serialize a {WINDOW}-point reference window (in '
                            'trajectory_publisher)'),
    }
    rounds = 2 if quick else 10
    figures = []
    for label, (inputs, ours, theirs, what) in cases.items():
        times = per_call_ns({'ours': ours, 'rclpy': theirs}, inputs, rounds, block=20,
                            warmup=min(20, len(inputs)))
        figures.append(Figure(
            f'cdr_{label}_p50', percentile(times['ours'], 50) / 1000.0,
            percentile(times['rclpy'], 50) / 1000.0, 'µs', 'lower',
            f'{what} with dftc_ros.ros.wire, p50', 'the same with rclpy message objects, p50',
            '', COMMAND, {'messages': len(inputs), 'rounds': rounds,
                          'calls': int(times['ours'].size)}))
    return figures


if __name__ == '__main__':
    print_figures(run, __doc__)
