"""The only place where ROS message types and core types meet.

Times travel as integer nanoseconds: sample k of a loop with period Δt has the stamp
k·Δt_ns, Δt_ns = round(Δt·1e9), and every node maps a stamp back to k with
:func:`stamp_index`, so the floats t_k = k·Δt that the core sees are the same in every
process and in the offline path. Frames follow REP-103/105: pose in ``header.frame_id``
(the world frame), twist in ``child_frame_id`` (the body frame), as nav_msgs/Odometry says.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Transform, Twist, WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from dftc_ros.core.certificate import ForceCommand
from dftc_ros.core.errors import InvalidStateError, PreviewError
from dftc_ros.core.model import State, Vector, check_vector
from dftc_ros.core.trajectory import ReferencePoint

CERTIFICATE_FIELDS = (
    't', 'ex', 'ey', 'ez', 'evx', 'evy', 'evz', 'lx', 'ly', 'lz',
    'V_position', 'V', 'V_next_predicted', 'dV', 'saturated')
"""Labels of the ``certificate`` Float64MultiArray, in order (also in its layout)."""


def dt_nanoseconds(dt: float) -> int:
    """Δt in integer nanoseconds, the grid step of every stamp."""
    return int(round(dt * 1e9))


def to_time(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def from_time(stamp) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def stamp_index(ns: int, dt_ns: int) -> int:
    """K with ns = k·Δt_ns; raise PreviewError if the stamp is off the Δt grid."""
    k, rest = divmod(ns, dt_ns)
    if rest > dt_ns // 2:
        k, rest = k + 1, rest - dt_ns
    if abs(rest) > max(1, dt_ns // 1000):
        raise PreviewError(f'stamp {ns * 1e-9:.9f} s is not on the Δt = {dt_ns * 1e-9:g} s grid')
    return k


def _xyz(v) -> Vector:
    return (v.x, v.y, v.z)


def rotate(q, v: Vector) -> Vector:
    """Rotate v by the unit quaternion q (x, y, z, w): R(q) v.

    Uses v' = v + 2w (u × v) + 2 u × (u × v) with u = (x, y, z), so the identity
    quaternion returns v bit for bit.
    """
    x, y, z, w = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def unit_quaternion(orientation) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a geometry_msgs/Quaternion, checked to be finite and of unit norm."""
    q = (orientation.x, orientation.y, orientation.z, orientation.w)
    norm = math.sqrt(sum(c * c for c in q))
    if not math.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise InvalidStateError(f'odometry orientation {q} is not a unit quaternion')
    return q


def odometry_to_state(msg: Odometry, position_limit: float = 1e6,
                      speed_limit: float = 1e6) -> State:
    """World-frame State from nav_msgs/Odometry; the body-frame twist is rotated to the world.

    Raises
    ------
    InvalidStateError
        On a non-finite or absurd (beyond the limits, m and m/s) value, or a quaternion that
        is not of unit norm.
    """
    position = check_vector('odometry position', _xyz(msg.pose.pose.position), position_limit)
    q = unit_quaternion(msg.pose.pose.orientation)
    body = check_vector('odometry twist', _xyz(msg.twist.twist.linear), speed_limit)
    return State(position, rotate(q, body))


def state_to_odometry(state: State, ns: int, world_frame: str, body_frame: str,
                      msg: Odometry | None = None) -> Odometry:
    """nav_msgs/Odometry of a translational state (identity attitude), stamped ``ns``."""
    msg = msg or Odometry()
    msg.header.stamp = to_time(ns)
    msg.header.frame_id = world_frame
    msg.child_frame_id = body_frame
    p = msg.pose.pose.position
    p.x, p.y, p.z = state.position
    msg.pose.pose.orientation.w = 1.0
    t = msg.twist.twist.linear  # body frame = world frame for the identity attitude
    t.x, t.y, t.z = state.velocity
    return msg


def force_to_wrench(force: Vector, ns: int, frame: str,
                    msg: WrenchStamped | None = None) -> WrenchStamped:
    """geometry_msgs/WrenchStamped of a world-frame force (N), stamped ``ns``."""
    msg = msg or WrenchStamped()
    msg.header.stamp = to_time(ns)
    msg.header.frame_id = frame
    f = msg.wrench.force
    f.x, f.y, f.z = force
    return msg


def wrench_to_force(msg: WrenchStamped) -> Vector:
    """The world-frame force (N) of a WrenchStamped, checked finite."""
    return check_vector('force setpoint', _xyz(msg.wrench.force))


def clock(ns: int) -> Clock:
    """rosgraph_msgs/Clock at ``ns``."""
    return Clock(clock=to_time(ns))


def preview_to_trajectory(points, start_ns: int, dt_ns: int, frame: str,
                          joint: str = 'base_link') -> MultiDOFJointTrajectory:
    """MultiDOFJointTrajectory whose i-th point is b_d, v_d, a_d at start + i·Δt."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = to_time(start_ns)
    msg.header.frame_id = frame
    msg.joint_names = [joint]
    for i, ref in enumerate(points):
        point = MultiDOFJointTrajectoryPoint()
        transform = Transform()
        transform.translation.x, transform.translation.y, transform.translation.z = ref.position
        transform.rotation.w = 1.0
        velocity, acceleration = Twist(), Twist()
        velocity.linear.x, velocity.linear.y, velocity.linear.z = ref.velocity
        acceleration.linear.x, acceleration.linear.y, acceleration.linear.z = ref.acceleration
        point.transforms, point.velocities, point.accelerations = [transform], [velocity], [
            acceleration]
        offset = i * dt_ns
        point.time_from_start = Duration(sec=offset // 1_000_000_000,
                                         nanosec=offset % 1_000_000_000)
        msg.points.append(point)
    return msg


def trajectory_to_preview(msg: MultiDOFJointTrajectory, dt_ns: int,
                          position_limit: float = 1e6) -> dict[int, ReferencePoint]:
    """{k: ReferencePoint} of a reference message; every point must sit on the Δt grid.

    Raises
    ------
    PreviewError
        If a point is off the grid or lacks velocity/acceleration.
    InvalidStateError
        If a value is not finite or absurd.
    """
    start = from_time(msg.header.stamp)
    result = {}
    for i, point in enumerate(msg.points):
        if not point.transforms:
            raise PreviewError(f'reference point {i} has no transform')
        offset = point.time_from_start.sec * 1_000_000_000 + point.time_from_start.nanosec
        k = stamp_index(start + offset, dt_ns)
        position = check_vector(f'reference point {i} position',
                                _xyz(point.transforms[0].translation), position_limit)
        velocity = (check_vector(f'reference point {i} velocity',
                                 _xyz(point.velocities[0].linear))
                    if point.velocities else (0.0, 0.0, 0.0))
        acceleration = (check_vector(f'reference point {i} acceleration',
                                     _xyz(point.accelerations[0].linear))
                        if point.accelerations else (0.0, 0.0, 0.0))
        result[k] = ReferencePoint(position, velocity, acceleration)
    return result


def certificate_message(command: ForceCommand, ns: int,
                        delta_lyapunov: float) -> Float64MultiArray:
    """std_msgs/Float64MultiArray of the certificate at t_k = ``ns`` (``CERTIFICATE_FIELDS``).

    ``dV`` is 𝒱_k - 𝒱_{k-1}, 0 when sample k-1 was not answered.
    """
    c = command.certificate
    data = [ns * 1e-9, *c.position_error, *c.velocity_error, *c.surface, c.position_lyapunov,
            c.lyapunov, c.lyapunov_next, delta_lyapunov, 1.0 if c.saturated else 0.0]
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=','.join(CERTIFICATE_FIELDS),
                                          size=len(data), stride=len(data))]
    msg.data = data
    return msg
