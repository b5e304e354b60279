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

"""Message <-> core conversions, without rclpy.init."""

import math

from dftc_ros.core.errors import InvalidStateError, PreviewError
from dftc_ros.core.laws import law_from
from dftc_ros.core.model import State
from dftc_ros.core.monitor import ERROR
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.core.timing import dt_nanoseconds
from dftc_ros.core.trajectory import Helix
from dftc_ros.ros import conversions as cv
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Odometry
import numpy as np
import pytest


def test_identity_rotation_is_exact():
    v = np.array((0.1234567890123, -9.87654321, 1e-17))
    assert np.array_equal(cv.rotate(np.array((0.0, 0.0, 0.0, 1.0)), v), v)


def odometry(child_frame_id='base_link'):
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = 'odom', child_frame_id
    return msg


def test_body_twist_is_rotated_into_the_world_frame():
    # yaw of +90 degrees: body x is world y (REP-103, z up)
    s = math.sqrt(0.5)
    msg = odometry()
    msg.pose.pose.orientation = Quaternion(x=0.0, y=0.0, z=s, w=s)
    msg.twist.twist.linear.x = 2.0
    state = cv.odometry_to_state(msg)
    np.testing.assert_allclose(state.velocity, (0.0, 2.0, 0.0), atol=1e-15)


def test_a_twist_in_the_world_frame_is_not_rotated():
    s = math.sqrt(0.5)
    msg = odometry(child_frame_id='odom')
    msg.pose.pose.orientation = Quaternion(x=0.0, y=0.0, z=s, w=s)
    msg.twist.twist.linear.x = 2.0
    np.testing.assert_array_equal(cv.odometry_to_state(msg).velocity, (2.0, 0.0, 0.0))


def test_an_empty_child_frame_id_is_rejected():
    msg = odometry(child_frame_id='')
    msg.pose.pose.orientation.w = 1.0
    with pytest.raises(InvalidStateError, match='child_frame_id is empty'):
        cv.odometry_to_state(msg)


def test_reference_times_must_increase():
    from dftc_ros.core.errors import PreviewError
    from dftc_ros.core.trajectory import Helix
    msg = cv.preview_to_trajectory(Helix().preview(0, 0.01, 4), 0, 10_000_000, 'odom')
    msg.points[3].time_from_start = msg.points[1].time_from_start
    with pytest.raises(PreviewError, match='point 3 at t = 0.010000 s is before point 2'):
        cv.trajectory_to_preview(msg, 10_000_000)


def test_non_unit_quaternion_is_rejected():
    msg = odometry()
    msg.pose.pose.orientation = Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)
    with pytest.raises(InvalidStateError, match='unit quaternion'):
        cv.odometry_to_state(msg)


def test_nan_in_odometry_is_rejected():
    msg = odometry()
    msg.pose.pose.orientation.w = 1.0
    msg.pose.pose.position.y = float('nan')
    with pytest.raises(InvalidStateError, match='position'):
        cv.odometry_to_state(msg)


def test_state_round_trip_and_frames():
    state = State(np.array((1.0, 2.0, 3.0)), np.array((0.5, -0.25, 0.125)))
    msg = cv.state_to_odometry(state, 123 * 10_000_000, 'odom', 'base_link')
    assert (msg.header.frame_id, msg.child_frame_id) == ('odom', 'base_link')
    assert cv.from_time(msg.header.stamp) == 1_230_000_000
    assert type(msg.pose.pose.position.x) is float  # a message float, not a numpy scalar
    assert cv.odometry_to_state(msg) == state


def test_preview_round_trip_is_exact():
    dt = 0.05
    dt_ns = dt_nanoseconds(dt)
    preview = Helix().preview(40, dt, 5)
    msg = cv.preview_to_trajectory(preview, 40 * dt_ns, dt_ns, 'odom')
    points = cv.trajectory_to_preview(msg, dt_ns)
    assert sorted(points) == [40, 41, 42, 43, 44]
    for k, sent in zip(range(40, 45), preview):
        for name in ('position', 'velocity', 'acceleration'):
            assert np.array_equal(getattr(points[k], name), getattr(sent, name)), (k, name)


def test_a_valid_window_is_read_as_columns_not_point_by_point(monkeypatch):
    # the quick path of a 50-point window at 1 kHz: a valid one never reaches the point by
    # point reading (which names a refusal); the same points either way
    dt_ns = dt_nanoseconds(0.01)
    msg = cv.preview_to_trajectory(Helix().preview(7, 0.01, 50), 7 * dt_ns, dt_ns, 'odom')
    slow = cv.trajectory_to_preview(msg, dt_ns)

    def refused(*args):
        raise AssertionError('a valid window was read point by point')
    monkeypatch.setattr(cv, '_points_one_by_one', refused)
    fast = cv.trajectory_to_preview(msg, dt_ns)
    assert sorted(fast) == sorted(slow) == list(range(7, 57))
    for k in fast:
        for name in ('position', 'velocity', 'acceleration'):
            assert np.array_equal(getattr(fast[k], name), getattr(slow[k], name)), (k, name)


def test_reference_point_off_the_grid_is_rejected():
    dt_ns = dt_nanoseconds(0.01)
    msg = cv.preview_to_trajectory(Helix().preview(0, 0.01, 3), 0, dt_ns, 'odom')
    msg.points[1].time_from_start.nanosec += 3_000_000
    with pytest.raises(PreviewError, match='not on the'):
        cv.trajectory_to_preview(msg, dt_ns)


@pytest.mark.parametrize('faults, error, match', [
    ({0: 'velocity', 1: 'position'}, InvalidStateError, 'reference point 0 velocity'),
    ({0: 'position', 1: 'transform'}, InvalidStateError, 'reference point 0 position'),
    ({2: 'acceleration'}, InvalidStateError, 'reference point 2 acceleration is not finite'),
    ({1: 'transform'}, PreviewError, 'reference point 1 has no transform'),
])
def test_a_window_s_refusal_names_its_first_bad_point(faults, error, match):
    # the values are checked as columns (a window at 1 kHz); a refusal still names the first
    # bad point in the window's order, as the point-by-point check did (a review of issue 16)
    msg = cv.preview_to_trajectory(Helix().preview(0, 0.01, 4), 0, dt_nanoseconds(0.01),
                                   'odom')
    for i, what in faults.items():
        point = msg.points[i]
        if what == 'transform':
            point.transforms = []
        elif what == 'position':
            point.transforms[0].translation.x = math.nan
        else:
            getattr(point, {'velocity': 'velocities', 'acceleration': 'accelerations'}[what]
                    )[0].linear.y = math.inf
    with pytest.raises(error, match=match):
        cv.trajectory_to_points(msg)


def test_certificate_message_is_labelled_with_the_law_output():
    law = law_from(ControllerSettings(gravity=(0.0, 0.0, 9.81)))
    out = law.force(np.array((1.0, 0.0, 0.0)), np.zeros(3), Helix().preview(0, 0.01, 3))
    msg = cv.certificate_message(out, 0, -0.5)
    labels = msg.layout.dim[0].label.split(',')
    assert labels == list(cv.CERTIFICATE_FIELDS)
    values = dict(zip(labels, msg.data))
    assert values['V'] == float(out.lyapunov)
    assert values['dV'] == -0.5
    assert values['ex'] == 1.0
    assert values['saturated'] == 0.0


def test_diagnostics_values_are_plain_reprs():
    array = cv.diagnostics('n: FTS law', ERROR, 'bad', '/uav1', {'V': np.float64(0.5), 'gaps': 2,
                                                                 'phase': 'running'},
                           0)
    status = array.status[0]
    assert status.level == DiagnosticStatus.ERROR
    # numbers as their repr, text as it is (no quotes: issue 19)
    assert {v.key: v.value for v in status.values} == {'V': '0.5', 'gaps': '2',
                                                       'phase': 'running'}


def test_the_recorder_reads_a_certificates_t_in_place():
    from dftc_ros.core.laws import law_from
    from dftc_ros.core.settings import ControllerSettings
    from dftc_ros.core.trajectory import Helix
    from dftc_ros.sim.recorder import CERTIFICATE_VALUES, sample_key
    from rclpy.serialization import serialize_message
    assert CERTIFICATE_VALUES == len(cv.CERTIFICATE_FIELDS)
    out = law_from(ControllerSettings()).force((1.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                               Helix().preview(3, 0.01, 3))
    data = serialize_message(cv.certificate_message(out, 30_000_000, 0.0))
    assert sample_key('std_msgs/msg/Float64MultiArray', data) == 30_000_000 * 1e-9  # t_k
