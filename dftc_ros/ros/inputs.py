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
The controller's inputs from their CDR bytes to ``ControllerLoop``: what its callbacks do.

(:func:`queued` serves the plants too: each realtime step takes the commands queued since.)

``fts_controller`` hands each odom and reference message to these as the bytes DDS gave it;
the tests hand them bytes of their own making with the node's clock readings, so every input
fault is tried on the node's own path with no process and no DDS (test_core_fault_matrix.py).
"""

from __future__ import annotations

from dftc_ros.core.errors import DftcError
from dftc_ros.ros import conversions, qos, wire


def _screened(loop, what: str, data: bytes, msgtype: str, steady_ns: int, sequence, read):
    """(message, value read from it), or (None, the refusal) for a second source or bad bytes."""
    loop.now = steady_ns
    refused = loop.foreign(what, sequence)
    if refused is not None:
        return None, refused
    try:
        msg = wire.decode(data, msgtype)
        return msg, read(msg)
    except DftcError as error:
        return None, loop.refuse(what, str(error))


def odometry(loop, data: bytes, node_ns: int, steady_ns: int, arrived: int = 0,
             sequence: int | None = None) -> list:
    """Decode and screen one nav_msgs/Odometry of publication ``sequence``; its commands."""
    limits = loop.settings.position_limit, loop.settings.speed_limit
    msg, state = _screened(loop, 'odometry', data, wire.ODOMETRY, steady_ns, sequence,
                           lambda msg: conversions.odometry_to_state(msg, *limits))
    if msg is None:
        return state
    return loop.odometry(conversions.from_time(msg.header.stamp), msg.header.frame_id, state,
                         node_ns, steady_ns, arrived)


def reference(loop, data: bytes, node_ns: int, steady_ns: int,
              sequence: int | None = None) -> list:
    """Decode and screen one trajectory_msgs/MultiDOFJointTrajectory; the loop's commands."""
    limit = loop.settings.position_limit
    msg, points = _screened(loop, 'reference', data, wire.TRAJECTORY, steady_ns, sequence,
                            lambda msg: conversions.trajectory_to_points(msg, limit))
    if msg is None:
        return points
    return loop.reference(msg.header.frame_id, points, node_ns, steady_ns)


def queued(sub):
    """
    Yield the (message, info) the middleware holds for ``sub``, as many as it holds.

    The message is its CDR bytes for a raw subscription, else the message object: what the
    executor would hand the callback.
    """
    for _ in range(qos.CONTROL.depth):      # what its queue can hold, at most
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
        if taken is None:
            return
        yield taken
