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
The only place where ROS message types and core types meet.

Times travel as integer nanoseconds: sample k of a loop with period Δt has the stamp
k·Δt_ns, and every node maps a stamp back to k with ``core.timing.sample_index``, so the
floats t_k = k·Δt that the core sees are the same in every process and in the offline path.
Frames follow REP-103/105: pose in ``header.frame_id`` (the world frame), twist in
``child_frame_id`` (the body frame), as nav_msgs/Odometry says. Core values are numpy arrays;
messages get Python floats (``tolist``/``float``), so nothing is rounded on the way.
"""

from __future__ import annotations

import struct
import time

from builtin_interfaces.msg import Duration, Time
from dftc_ros.core.errors import InvalidStateError, PreviewError
from dftc_ros.core.laws import LawOutput
from dftc_ros.core.model import check_vector, State
from dftc_ros.core.timing import dt_nanoseconds, NANOSECONDS, sample_index
from dftc_ros.core.trajectory import ReferencePoint
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Transform, Twist, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

__all__ = ['dt_nanoseconds']  # re-exported: the one rule lives in core.timing

CERTIFICATE_FIELDS = (
    't', 'ex', 'ey', 'ez', 'evx', 'evy', 'evz', 'lx', 'ly', 'lz',
    'V_position', 'V', 'V_next_predicted', 'dV', 'saturated')
"""Labels of the ``certificate`` Float64MultiArray, in order (also in its layout)."""

CERTIFICATE_KEYS = (*CERTIFICATE_FIELDS, 'thrust')
"""Keys of the named certificate (``certificate_fields``, docs/views.md): the certificate's
fields by name, and the thrust ‖F‖ (N) of the force published for the same t_k."""

#: ``DiagnosticStatus.name`` of the named certificate: PlotJuggler names its series
#: ``/certificate_fields/certificate/<key>`` (topic/name/key: the hardware_id is empty).
CERTIFICATE_STATUS = 'certificate'


def to_time(ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=ns // NANOSECONDS, nanosec=ns % NANOSECONDS)


def from_time(stamp) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


_ZERO_VECTOR = (0.0, 0.0, 0.0)


def _xyz(v) -> tuple[float, float, float]:
    return (v.x, v.y, v.z)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """
    Rotate v by the unit quaternion q = (x, y, z, w): R(q) v.

    Uses v' = v + w t + u × t with u = (x, y, z), t = 2 u × v, so the identity quaternion
    returns v bit for bit.
    """
    x, y, z, w = (float(c) for c in q)       # on floats: np.cross costs 40 µs a call
    vx, vy, vz = (float(c) for c in v)
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return np.array((vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz),
                     vz + w * tz + (x * ty - y * tx)))


def unit_quaternion(orientation) -> np.ndarray:
    """(x, y, z, w) of a geometry_msgs/Quaternion, checked to be finite and of unit norm."""
    q = np.array((orientation.x, orientation.y, orientation.z, orientation.w))
    norm = float(np.sqrt(q @ q))
    if not np.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise InvalidStateError(f'odometry orientation {q.tolist()} is not a unit quaternion')
    return q


def odometry_to_state(msg: Odometry, position_limit: float = 1e6,
                      speed_limit: float = 1e6) -> State:
    """
    World-frame State from nav_msgs/Odometry.

    The pose is in ``header.frame_id`` (the world frame, checked by the caller); the twist is
    in ``child_frame_id``, as the message defines it: when that is the world frame itself the
    twist is taken as it is, otherwise it is the body frame and is rotated into the world by
    the pose's orientation. An empty ``child_frame_id`` says neither, and is refused.

    Raises
    ------
    InvalidStateError
        On a non-finite or absurd (beyond the limits, m and m/s) value, a quaternion that is
        not of unit norm, or an empty child_frame_id.

    """
    if not msg.child_frame_id:
        raise InvalidStateError('odometry child_frame_id is empty: the frame of its twist is '
                                'unknown (give the body frame, or the world frame for a '
                                'world-frame twist)')
    position = check_vector('odometry position', _xyz(msg.pose.pose.position), position_limit)
    q = unit_quaternion(msg.pose.pose.orientation)
    twist = check_vector('odometry twist', _xyz(msg.twist.twist.linear), speed_limit)
    if msg.child_frame_id == msg.header.frame_id:
        return State(position, twist)
    return State(position, rotate(q, twist))


def state_to_odometry(state: State, ns: int, world_frame: str, body_frame: str,
                      msg: Odometry | None = None) -> Odometry:
    """nav_msgs/Odometry of a translational state (identity attitude), stamped ``ns``."""
    msg = msg or Odometry()
    msg.header.stamp = to_time(ns)
    msg.header.frame_id = world_frame
    msg.child_frame_id = body_frame
    p = msg.pose.pose.position
    p.x, p.y, p.z = state.position.tolist()
    msg.pose.pose.orientation.w = 1.0
    t = msg.twist.twist.linear  # body frame = world frame for the identity attitude
    t.x, t.y, t.z = state.velocity.tolist()
    return msg


def pose_twist_to_odometry(position, velocity, attitude, body_rates, ns: int,
                           world_frame: str, body_frame: str,
                           msg: Odometry | None = None) -> Odometry:
    """
    Build nav_msgs/Odometry of a rigid body, stamped ``ns``, its twist in the body frame.

    ``position`` and ``velocity`` are in the world frame (m, m/s), ``attitude`` the
    body-to-world quaternion (x, y, z, w), ``body_rates`` rad/s in the body frame. The
    linear twist goes out as R(q)ᵀ v (REP-105: the twist is in ``child_frame_id``), which
    :func:`odometry_to_state` rotates back.
    """
    msg = msg or Odometry()
    msg.header.stamp = to_time(ns)
    msg.header.frame_id = world_frame
    msg.child_frame_id = body_frame
    p = msg.pose.pose.position
    p.x, p.y, p.z = (float(c) for c in position)
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(c) for c in attitude)
    x, y, z, w = attitude
    t = msg.twist.twist.linear
    t.x, t.y, t.z = rotate(np.array((-x, -y, -z, w)), velocity).tolist()
    r = msg.twist.twist.angular
    r.x, r.y, r.z = (float(c) for c in body_rates)
    return msg


def vector_of(msg: Vector3Stamped, what: str) -> np.ndarray:
    """Return the vector of a Vector3Stamped, checked finite (``what`` names it in errors)."""
    return check_vector(what, _xyz(msg.vector))


def force_to_wrench(force, ns: int, frame: str,
                    msg: WrenchStamped | None = None) -> WrenchStamped:
    """geometry_msgs/WrenchStamped of a world-frame force (N, shape (3,)), stamped ``ns``."""
    msg = msg or WrenchStamped()
    msg.header.stamp = to_time(ns)
    msg.header.frame_id = frame
    f = msg.wrench.force
    f.x, f.y, f.z = np.asarray(force, dtype=float).tolist()
    return msg


def acceleration_setpoint(acceleration, ns: int, frame: str,
                          msg: Vector3Stamped | None = None) -> Vector3Stamped:
    """geometry_msgs/Vector3Stamped of a world-frame acceleration (m/s²), stamped ``ns``."""
    msg = msg or Vector3Stamped()
    msg.header.stamp = to_time(ns)
    msg.header.frame_id = frame
    v = msg.vector
    v.x, v.y, v.z = np.asarray(acceleration, dtype=float).tolist()
    return msg


def wrench_to_force(msg: WrenchStamped) -> np.ndarray:
    """Return the world-frame force (N) of a WrenchStamped, checked finite."""
    return check_vector('force setpoint', _xyz(msg.wrench.force))


def clock(ns: int) -> Clock:
    """rosgraph_msgs/Clock at ``ns``."""
    return Clock(clock=to_time(ns))


def preview_to_trajectory(points, start_ns: int, dt_ns: int, frame: str,
                          joint: str = 'base_link') -> MultiDOFJointTrajectory:
    """Build a MultiDOFJointTrajectory whose i-th point is b_d, v_d, a_d at start + i·Δt."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = to_time(start_ns)
    msg.header.frame_id = frame
    msg.joint_names = [joint]
    for i, ref in enumerate(points):
        point = MultiDOFJointTrajectoryPoint()
        transform = Transform()
        t = transform.translation
        t.x, t.y, t.z = np.asarray(ref.position, dtype=float).tolist()
        transform.rotation.w = 1.0
        velocity, acceleration = Twist(), Twist()
        v, a = velocity.linear, acceleration.linear
        v.x, v.y, v.z = np.asarray(ref.velocity, dtype=float).tolist()
        a.x, a.y, a.z = np.asarray(ref.acceleration, dtype=float).tolist()
        point.transforms, point.velocities, point.accelerations = (
            [transform], [velocity], [acceleration])
        offset = i * dt_ns
        point.time_from_start = Duration(sec=offset // NANOSECONDS,
                                         nanosec=offset % NANOSECONDS)
        msg.points.append(point)
    return msg


def trajectory_to_points(msg: MultiDOFJointTrajectory, position_limit: float = 1e6
                         ) -> dict[int, ReferencePoint]:
    """
    {t_ns: ReferencePoint} of a reference message, t = header.stamp + time_from_start.

    The message's own convention: ``header.stamp`` is the trajectory's start and each point
    carries its time in ``time_from_start``, on any grid or none.

    Raises
    ------
    PreviewError
        If a point has no transform, or is not after the one before it.
    InvalidStateError
        If a value is not finite or absurd.

    """
    start = from_time(msg.header.stamp)
    points = _points_at_once(start, msg.points, position_limit)
    # a refusal is named by the point-by-point reading: its first bad point
    return points if points is not None else _points_one_by_one(start, msg.points,
                                                                position_limit)


def _points_at_once(start: int, points, position_limit: float) -> dict | None:
    """Return the points of a valid window, its values checked as columns; else None."""
    times = [start + from_time(p.time_from_start) for p in points]
    if not all(p.transforms for p in points) or any(a >= b for a, b in zip(times, times[1:])):
        return None
    if not points:
        return {}
    zero = _ZERO_VECTOR
    try:
        columns = (
            check_vector('reference positions',
                         [_xyz(p.transforms[0].translation) for p in points], position_limit),
            check_vector('reference velocities',
                         [_xyz(p.velocities[0].linear) if p.velocities else zero
                          for p in points]),
            check_vector('reference accelerations',
                         [_xyz(p.accelerations[0].linear) if p.accelerations else zero
                          for p in points]))
    except InvalidStateError:
        return None
    return {t: ReferencePoint(b, v, a) for t, b, v, a in zip(times, *columns)}


def _points_one_by_one(start: int, points, position_limit: float) -> dict[int, ReferencePoint]:
    result, last = {}, None
    for i, point in enumerate(points):
        if not point.transforms:
            raise PreviewError(f'reference point {i} has no transform')
        t = start + from_time(point.time_from_start)
        if last is not None and t <= last:
            order = 'a duplicate of' if t == last else 'before'
            raise PreviewError(f'reference point {i} at t = {t * 1e-9:.6f} s is {order} point '
                               f'{i - 1}: the times of a trajectory must increase')
        last = t
        position = check_vector(f'reference point {i} position',
                                _xyz(point.transforms[0].translation), position_limit)
        velocity = (check_vector(f'reference point {i} velocity',
                                 _xyz(point.velocities[0].linear))
                    if point.velocities else np.zeros(3))
        acceleration = (check_vector(f'reference point {i} acceleration',
                                     _xyz(point.accelerations[0].linear))
                        if point.accelerations else np.zeros(3))
        result[t] = ReferencePoint(position, velocity, acceleration)
    return result


def trajectory_to_preview(msg: MultiDOFJointTrajectory, dt_ns: int,
                          position_limit: float = 1e6) -> dict[int, ReferencePoint]:
    """
    {k: ReferencePoint} of a reference message whose every point sits on the Δt grid.

    Raises
    ------
    PreviewError
        If a point is off the grid, or as :func:`trajectory_to_points`.
    InvalidStateError
        As :func:`trajectory_to_points`.

    """
    return {sample_index(t, dt_ns): point
            for t, point in trajectory_to_points(msg, position_limit).items()}


def certificate_message(out: LawOutput, ns: int, rise: float) -> Float64MultiArray:
    """
    std_msgs/Float64MultiArray of the certificate at t_k = ``ns`` (``CERTIFICATE_FIELDS``).

    ``rise`` (``dV``) is 𝒱_k - 𝒱_{k-1}, 0 when sample k-1 was not answered.
    """
    data = certificate_values(out, ns, rise)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=','.join(CERTIFICATE_FIELDS),
                                          size=len(data), stride=len(data))]
    msg.data = data
    return msg


def diagnostics(name: str, level: int, message: str, hardware_id: str, values: dict,
                stamp_ns: int | None = None) -> DiagnosticArray:
    """
    diagnostic_msgs/DiagnosticArray of one status; ``level`` is OK, WARN or ERROR.

    Each number goes out as its ``repr``, text as it is (``KeyValue`` holds strings). Every
    node stamps its statuses with the system (wall) clock unless told otherwise, so that
    /diagnostics is on one clock whatever each node's clock is (sim time under use_sim_time).
    """
    status = DiagnosticStatus(level=bytes([level]), name=name, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=key, value=value if isinstance(value, str)
                              else repr(_plain_number(value)))
                     for key, value in values.items()]
    array = DiagnosticArray(status=[status])
    array.header.stamp = to_time(time.time_ns() if stamp_ns is None else stamp_ns)
    return array


def hardware_id(node) -> str:
    """
    Return the vehicle a node's statuses are about: its namespace (``/uav1``), else its name.

    One id for every node of a vehicle, so that /diagnostics groups by vehicle; never '/'.
    """
    namespace = node.get_namespace()
    return namespace if namespace != '/' else node.get_name()


def _plain_number(value):
    """Return a numpy scalar as the Python number it holds, anything else as it is."""
    return value.item() if isinstance(value, np.generic) else value


# -- the views (docs/views.md): the named certificate and the paths, as CDR bytes -----------
# Both are built here without rclpy's message objects (which cost ~20 µs per PoseStamped and
# per KeyValue): the controller publishes the named certificate every sample, and a Path of
# thousands of poses would stall its loop. test/test_conversions.py reads the bytes back with
# rclpy's deserializer.

_CDR_LE = b'\x00\x01\x00\x00'                 # encapsulation: CDR, little endian
_PAD = (b'', b'\x00\x00\x00', b'\x00\x00', b'\x00')   # to the next multiple of 4, by length % 4


def _cdr_string(text: str | bytes) -> bytes:
    """
    Encode a CDR string (uint32 length with the NUL, the bytes, NUL) padded to 4 bytes.

    Starting on a multiple of 4, it ends on one, so such pieces can be concatenated.
    """
    data = text.encode() if isinstance(text, str) else text
    return struct.pack('<I', len(data) + 1) + data + b'\x00' + _PAD[(len(data) + 1) % 4]


_CERTIFICATE_KEY_BYTES = tuple(_cdr_string(key) for key in CERTIFICATE_KEYS)


def certificate_fields_cdr(values, ns: int, frame: str, level: int = 0) -> bytes:
    """
    diagnostic_msgs/DiagnosticArray bytes of the certificate by name (``certificate_fields``).

    One status, ``name`` :data:`CERTIFICATE_STATUS`, empty ``message`` and ``hardware_id``,
    ``level`` the certificate monitor's (OK, WARN, ERROR), and one KeyValue per
    :data:`CERTIFICATE_KEYS`, in order, whose value is the float's ``repr`` (it reads back as
    the same double); ``header.stamp`` is t_k = ``ns``. PlotJuggler plots each as
    ``/certificate_fields/certificate/<key>``, Foxglove as
    ``/certificate_fields.status[0].values[:]{key=="<key>"}.value``.
    """
    if len(values) != len(CERTIFICATE_KEYS):
        raise ValueError(f'{len(values)} values for the {len(CERTIFICATE_KEYS)} keys')
    head = (_CDR_LE + struct.pack('<iI', ns // NANOSECONDS, ns % NANOSECONDS)
            + _cdr_string(frame) + struct.pack('<IB', 1, level)
            # level is 1 byte: pad to 4 with the name string's length
            + b'\x00\x00\x00' + _cdr_string(CERTIFICATE_STATUS) + _cdr_string('')
            + _cdr_string('') + struct.pack('<I', len(values)))
    return head + b''.join(key + _cdr_string(repr(float(value)))
                           for key, value in zip(_CERTIFICATE_KEY_BYTES, values))


def certificate_values(out: LawOutput, ns: int, rise: float) -> list[float]:
    """Return the certificate's values in :data:`CERTIFICATE_FIELDS` order."""
    return [ns * 1e-9, *out.position_error.tolist(), *out.velocity_error.tolist(),
            *out.surface.tolist(), float(out.position_lyapunov), float(out.lyapunov),
            float(out.lyapunov_next), float(rise), 1.0 if out.saturated else 0.0]


def path_cdr(stamps_ns, positions, frame: str, stamp_ns: int) -> bytes:
    """
    nav_msgs/Path bytes: one PoseStamped per position (m, world frame), identity attitude.

    ``stamps_ns`` (N integers) stamp the poses, ``stamp_ns`` the path; every header has the
    frame ``frame``. The poses are built at once as a numpy record array: after the first
    (whose padding depends on where it starts), each starts on a multiple of 8, so they all
    share one layout.
    """
    stamps = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
    xyz = np.asarray(positions, dtype=float).reshape(-1, 3)
    if len(stamps) != len(xyz):
        raise ValueError(f'{len(stamps)} stamps for {len(xyz)} positions')
    frame_bytes = _cdr_string(frame)
    head = (struct.pack('<iI', stamp_ns // NANOSECONDS, stamp_ns % NANOSECONDS) + frame_bytes
            + struct.pack('<I', len(stamps)))
    body = bytearray(head)
    if len(stamps):
        body += _pose_stamped(int(stamps[0]), xyz[0], frame_bytes, len(body))  # where it falls
        rest = len(stamps) - 1
        if rest:
            start = len(body)                   # a multiple of 8: the first pose ends on its z/w
            pad = (-(start + 8 + len(frame_bytes))) % 8
            offset = 8 + len(frame_bytes) + pad
            record = np.dtype({'names': ['sec', 'nanosec', 'frame', 'pose'],
                               'formats': ['<i4', '<u4', f'S{len(frame_bytes)}', ('<f8', 7)],
                               'offsets': [0, 4, 8, offset], 'itemsize': offset + 56})
            poses = np.zeros(rest, dtype=record)
            poses['sec'] = stamps[1:] // NANOSECONDS
            poses['nanosec'] = stamps[1:] % NANOSECONDS
            poses['frame'] = frame_bytes
            poses['pose'][:, 0:3] = xyz[1:]
            poses['pose'][:, 6] = 1.0           # orientation w
            body += poses.tobytes()
    return _CDR_LE + bytes(body)


def _pose_stamped(ns: int, xyz, frame_bytes: bytes, offset: int) -> bytes:
    """One PoseStamped's CDR bytes starting at ``offset`` (a multiple of 4) of the stream."""
    head = struct.pack('<iI', ns // NANOSECONDS, ns % NANOSECONDS) + frame_bytes
    pad = b'\x00' * ((-(offset + len(head))) % 8)
    x, y, z = (float(c) for c in xyz)
    return head + pad + struct.pack('<7d', x, y, z, 0.0, 0.0, 0.0, 1.0)
