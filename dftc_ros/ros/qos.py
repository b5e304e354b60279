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

"""QoS profiles of the dftc_ros topics."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: odom, force_setpoint, reference, certificate: every sample matters to the lockstep loop.
#: The depth is 1 s at 1 kHz: a reader (the controller, a recorder) may stall that long
#: without losing a sample. With 100, ``python bench/ros_latency.py --rate 1000 --seconds
#: 10`` lost 97-153 of 10 000 samples to the 50-80 ms scheduling stalls of the benchmark
#: machine; with 1000, none (the ``skipped`` detail of docs/benchmarks.md), for under 1 MB
#: more resident memory per node.
CONTROL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)


def odometry(reliability: str) -> QoSProfile:
    """Return the controller's odom subscription profile: CONTROL, or it best effort."""
    if reliability == 'reliable':
        return CONTROL
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=CONTROL.depth,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


#: /clock as published by the plant; reliable, so it also serves best-effort subscribers.
CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                   reliability=ReliabilityPolicy.RELIABLE)

#: /diagnostics, as diagnostic_updater publishes it.
DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE)

#: What a recorder subscribes with: reliable and deep, so it keeps up with a burst.
RECORDER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

#: desired_path and flown_path (nav_msgs/Path): the last one kept for late subscribers
#: (RViz's Path display with durability "Transient Local", Foxglove's bridge, a recorder).
#: Volatile subscribers (RViz's default) match too, and get the next one.
PATH = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                  reliability=ReliabilityPolicy.RELIABLE,
                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
