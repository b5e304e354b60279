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

"""dftc_ros.ros.wire: rosbags' CDR codec gives the bytes and values rclpy gives."""

import math

from dftc_ros.core.model import State
from dftc_ros.core.trajectory import ReferencePoint
from dftc_ros.ros import conversions, wire
from geometry_msgs.msg import WrenchStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

DT_NS = 10_000_000
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
vectors = st.tuples(finite, finite, finite)
arrays = vectors.map(np.array)
points = st.builds(ReferencePoint, arrays, arrays, arrays)
frames = st.text(st.characters(min_codepoint=33, max_codepoint=0x2FF), max_size=12)


@settings(max_examples=60, deadline=None)
@given(st.lists(points, min_size=1, max_size=60), st.integers(0, 2**31 - 1),
       st.sampled_from([1_000_000, DT_NS, 100_000_000, 1_234_567]), frames)
def test_trajectory_bytes_read_back_as_the_message_rclpy_builds(window, k, dt_ns, frame):
    # Not byte for byte: Fast CDR leaves its alignment padding uninitialised, rosbags zeroes it.
    start = k * dt_ns % (2**31 * 1_000_000_000)
    ours = wire.preview_to_trajectory_cdr(window, start, dt_ns, frame)
    built = conversions.preview_to_trajectory(window, start, dt_ns, frame)
    assert len(ours) == len(serialize_message(built))
    assert deserialize_message(ours, MultiDOFJointTrajectory) == built


@settings(max_examples=60, deadline=None)
@given(st.lists(points, min_size=1, max_size=60), st.integers(0, 10**6))
def test_decoded_trajectory_gives_the_same_preview(window, k):
    data = serialize_message(conversions.preview_to_trajectory(window, k * DT_NS, DT_NS, 'odom'))
    ours = conversions.trajectory_to_preview(wire.decode(data, wire.TRAJECTORY), DT_NS, 1e7)
    theirs = conversions.trajectory_to_preview(
        deserialize_message(data, MultiDOFJointTrajectory), DT_NS, 1e7)
    assert sorted(ours) == sorted(theirs) == list(range(k, k + len(window)))
    for j, sent in zip(sorted(ours), window):
        for name in ('position', 'velocity', 'acceleration'):
            assert np.array_equal(getattr(ours[j], name), getattr(theirs[j], name))
            assert np.array_equal(getattr(ours[j], name), getattr(sent, name))


unit = st.tuples(*(st.floats(-1.0, 1.0) for _ in range(4))).filter(
    lambda q: sum(c * c for c in q) > 0.1)


@settings(max_examples=100, deadline=None)
@given(vectors, st.tuples(*(st.floats(-1e5, 1e5) for _ in range(3))), unit,
       st.integers(0, 10**9))
def test_decoded_odometry_gives_the_same_state(position, velocity, q, k):
    norm = math.sqrt(sum(c * c for c in q))
    msg = conversions.state_to_odometry(State(np.array(position), np.array(velocity)),
                                        k * DT_NS, 'odom', 'base')
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (c / norm for c in q)
    data = serialize_message(msg)
    ours, theirs = wire.decode(data, wire.ODOMETRY), deserialize_message(data, Odometry)
    assert conversions.odometry_to_state(ours, 1e7, 1e7) == \
        conversions.odometry_to_state(theirs, 1e7, 1e7)
    assert conversions.from_time(ours.header.stamp) == k * DT_NS
    assert (ours.header.frame_id, ours.child_frame_id) == ('odom', 'base')


@settings(max_examples=100, deadline=None)
@given(vectors, st.integers(0, 10**9))
def test_decoded_wrench_gives_the_same_force(force, k):
    data = serialize_message(conversions.force_to_wrench(force, k * DT_NS, 'odom'))
    ours, theirs = wire.decode(data, wire.WRENCH_STAMPED), deserialize_message(data,
                                                                               WrenchStamped)
    assert np.array_equal(conversions.wrench_to_force(ours), force)
    assert np.array_equal(conversions.wrench_to_force(theirs), force)
    assert conversions.from_time(ours.header.stamp) == k * DT_NS


@pytest.mark.parametrize('msgtype', [wire.ODOMETRY, wire.WRENCH_STAMPED, wire.TRAJECTORY])
def test_bytes_of_another_shape_are_refused_by_name(msgtype):
    data = serialize_message(conversions.force_to_wrench((1.0, 2.0, 3.0), 0, 'odom'))
    for bad in (b'', data[:10], b'\x00\x01\x00\x00' + b'\xff' * 40):
        with pytest.raises(wire.UndecodableMessageError, match=msgtype):
            wire.decode(bad, msgtype)
