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
The hot topics as serialized CDR, decoded and encoded by rosbags' generated codec.

rclpy turns every nested message it takes into a Python object through checked
constructors and setters: on the benchmark machine a 50-point ``reference`` window costs
1.0 ms to take and 0.83 ms to build and serialize, an Odometry 36 µs and a WrenchStamped
15 µs to take; the same bytes through ``rosbags``' CDR codec cost 3-4.4 times less (0.33 ms,
0.29 ms, 8 µs and 3.7 µs; ``bash .ci/dev bench --only cdr_codec``, docs/benchmarks.md).
So the nodes subscribe to odom, force_setpoint and reference with ``raw=True`` and decode
here, and the trajectory publisher publishes the window's bytes. The decoded objects carry
the field names of the rclpy messages, so the functions of :mod:`dftc_ros.ros.conversions`
read either, and rclpy reads the window's bytes back as the message it would have built
(test/test_wire.py, on random messages; the bytes differ only in CDR's alignment padding,
which Fast CDR leaves uninitialised).
"""

from __future__ import annotations

import struct

from dftc_ros.core.errors import DftcError
import numpy as np
from rosbags.serde import SerdeError
from rosbags.typesys import get_typestore, Stores

#: The message definitions of ROS 2 Jazzy, as rosbags ships them.
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

ODOMETRY = 'nav_msgs/msg/Odometry'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'
TRAJECTORY = 'trajectory_msgs/msg/MultiDOFJointTrajectory'

_T = TYPESTORE.types
_Time, _Duration, _Header = (_T['builtin_interfaces/msg/Time'],
                             _T['builtin_interfaces/msg/Duration'], _T['std_msgs/msg/Header'])
_Vector3, _Quaternion = _T['geometry_msgs/msg/Vector3'], _T['geometry_msgs/msg/Quaternion']
_Transform, _Twist = _T['geometry_msgs/msg/Transform'], _T['geometry_msgs/msg/Twist']
_Point = _T['trajectory_msgs/msg/MultiDOFJointTrajectoryPoint']
_Trajectory = _T[TRAJECTORY]
_IDENTITY = _Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
_ZERO = _Vector3(x=0.0, y=0.0, z=0.0)
_NS = 1_000_000_000


class UndecodableMessageError(DftcError):
    """Bytes that are not a CDR message of the expected type."""


def decode(data, msgtype: str):
    """
    Decode CDR ``data`` of type ``msgtype`` into its message object (a rosbags dataclass).

    Raises
    ------
    UndecodableMessageError
        If the bytes are too short or not of that type.

    """
    try:
        return TYPESTORE.deserialize_cdr(data, msgtype)
    except (SerdeError, struct.error, IndexError, ValueError, UnicodeDecodeError,
            MemoryError) as error:
        raise UndecodableMessageError(f'{len(data)} bytes that are not a {msgtype}: '
                                      f'{error}') from None


def preview_to_trajectory_cdr(points, start_ns: int, dt_ns: int, frame: str,
                              joint: str = 'base_link') -> bytes:
    """
    Return the CDR bytes of ``conversions.preview_to_trajectory(...)``, built without rclpy.

    Point i holds b_d (transform translation, identity rotation), v_d and a_d (linear parts)
    at start + i·Δt; ``time_from_start`` is i·Δt.
    """
    msg_points = []
    for i, ref in enumerate(points):
        px, py, pz = np.asarray(ref.position, dtype=float).tolist()
        vx, vy, vz = np.asarray(ref.velocity, dtype=float).tolist()
        ax, ay, az = np.asarray(ref.acceleration, dtype=float).tolist()
        offset = i * dt_ns
        msg_points.append(_Point(
            transforms=[_Transform(translation=_Vector3(x=px, y=py, z=pz), rotation=_IDENTITY)],
            velocities=[_Twist(linear=_Vector3(x=vx, y=vy, z=vz), angular=_ZERO)],
            accelerations=[_Twist(linear=_Vector3(x=ax, y=ay, z=az), angular=_ZERO)],
            time_from_start=_Duration(sec=offset // _NS, nanosec=offset % _NS)))
    msg = _Trajectory(header=_Header(stamp=_Time(sec=start_ns // _NS, nanosec=start_ns % _NS),
                                     frame_id=frame),
                      joint_names=[joint], points=msg_points)
    return bytes(TYPESTORE.serialize_cdr(msg, TRAJECTORY))
