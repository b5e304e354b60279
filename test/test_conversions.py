"""Message <-> core conversions, without rclpy.init."""

import math

import pytest
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Odometry

from dftc_ros.core.discrete import DiscreteFTSLaw, DiscreteGains
from dftc_ros.core.errors import InvalidStateError, PreviewError
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.trajectory import Helix
from dftc_ros.ros import conversions as cv


def test_identity_rotation_is_exact():
    v = (0.1234567890123, -9.87654321, 1e-17)
    assert cv.rotate((0.0, 0.0, 0.0, 1.0), v) == v


def test_body_twist_is_rotated_into_the_world_frame():
    # yaw of +90 degrees: body x is world y (REP-103, z up)
    s = math.sqrt(0.5)
    msg = Odometry()
    msg.pose.pose.orientation = Quaternion(x=0.0, y=0.0, z=s, w=s)
    msg.twist.twist.linear.x = 2.0
    state = cv.odometry_to_state(msg)
    assert state.velocity == pytest.approx((0.0, 2.0, 0.0), abs=1e-15)


def test_non_unit_quaternion_is_rejected():
    msg = Odometry()
    msg.pose.pose.orientation = Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)
    with pytest.raises(InvalidStateError, match='unit quaternion'):
        cv.odometry_to_state(msg)


def test_nan_in_odometry_is_rejected():
    msg = Odometry()
    msg.pose.pose.orientation.w = 1.0
    msg.pose.pose.position.y = float('nan')
    with pytest.raises(InvalidStateError, match='position'):
        cv.odometry_to_state(msg)


def test_state_round_trip_and_frames():
    state = State((1.0, 2.0, 3.0), (0.5, -0.25, 0.125))
    msg = cv.state_to_odometry(state, 123 * 10_000_000, 'odom', 'base_link')
    assert (msg.header.frame_id, msg.child_frame_id) == ('odom', 'base_link')
    assert cv.from_time(msg.header.stamp) == 1_230_000_000
    assert cv.odometry_to_state(msg) == state


@pytest.mark.parametrize('dt', [0.01, 0.05, 0.1, 0.005, 0.001])
def test_stamp_index_on_the_grid(dt):
    dt_ns = cv.dt_nanoseconds(dt)
    for k in (0, 1, 7, 999, 123456):
        assert cv.stamp_index(k * dt_ns, dt_ns) == k


def test_stamp_off_the_grid_is_rejected():
    with pytest.raises(PreviewError, match='not on the'):
        cv.stamp_index(15_000_000, 10_000_000)


def test_preview_round_trip_is_exact():
    helix = Helix()
    dt = 0.05
    dt_ns = cv.dt_nanoseconds(dt)
    preview = helix.preview(40, dt, 5)
    msg = cv.preview_to_trajectory(preview.points, 40 * dt_ns, dt_ns, 'odom')
    points = cv.trajectory_to_preview(msg, dt_ns)
    assert sorted(points) == [40, 41, 42, 43, 44]
    assert [points[k] for k in range(40, 45)] == list(preview.points)


def test_certificate_message_is_labelled():
    law = DiscreteFTSLaw(VehicleModel(4.0, 0.01, (0.0, 0.0, 9.81)), DiscreteGains())
    command = law.force(State((1.0, 0.0, 0.0), (0.0, 0.0, 0.0)), Helix().preview(0, 0.01, 3))
    msg = cv.certificate_message(command, 0, -0.5)
    labels = msg.layout.dim[0].label.split(',')
    assert labels == list(cv.CERTIFICATE_FIELDS)
    values = dict(zip(labels, msg.data))
    assert values['V'] == command.certificate.lyapunov
    assert values['dV'] == -0.5
    assert values['ex'] == 1.0
