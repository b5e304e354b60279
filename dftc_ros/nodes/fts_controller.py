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
fts_controller: odom + reference in, force_setpoint out, with its stability certificate.

Each output is a geometry_msgs/WrenchStamped on ``force_setpoint`` (world frame) and, read by
someone, the same as a = F/m + g on ``accel_setpoint``, the law's certificate
(``conversions.CERTIFICATE_FIELDS``) and the same by name on ``certificate_fields``
(docs/views.md); ``flown_path`` every ``flown_path_period``. What to answer, when to fail
safe and what to report is ``core.controller.ControllerLoop``'s (docs/reliability.md): this
node decodes, hands it the clock readings, publishes what it returns and its status.
"""

from __future__ import annotations

import collections
import sys
import time

from dftc_ros.core.controller import ControllerLoop
from dftc_ros.core.laws import law_from
from dftc_ros.core.model import norm
from dftc_ros.core.monitor import ERROR
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.ros import conversions, inputs, qos
from dftc_ros.ros.parameters import as_declared_types, changed_settings, declare_settings
from dftc_ros.ros.runner import run_node
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import qos_policy_name_from_kind
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory


class FTSControllerNode(Node):
    """Thin adapter around ``core.controller.ControllerLoop``."""

    def __init__(self, startup=None):
        super().__init__('fts_controller')
        self.settings = declare_settings(self, ControllerSettings, startup)
        self.loop = ControllerLoop(self.settings, law_from(self.settings))
        self.change = None            # (settings, law) checked by on_set_parameters
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.wrench, self.accel = WrenchStamped(), Vector3Stamped()
        self.readers = {}             # output -> has a subscriber (looked at by the watchdog)
        (self.force_pub, self.accel_pub, self.certificate_pub, self.diagnostics_pub,
         self.fields_pub, self.flown_pub) = (self.create_publisher(*p) for p in (
             (WrenchStamped, 'force_setpoint', qos.CONTROL),
             (Vector3Stamped, 'accel_setpoint', qos.CONTROL),
             (Float64MultiArray, 'certificate', qos.CONTROL),
             (DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS),
             (DiagnosticArray, 'certificate_fields', qos.CONTROL), (Path, 'flown_path', qos.PATH)))
        self.flown = collections.deque(maxlen=self.settings.flown_path_length)
        self.flown_latest = None      # (t_k ns, position) of the last answer
        self.flown_timer = None
        self.start_flown_timer()
        # odom and reference are taken as CDR bytes and decoded by dftc_ros.ros.wire, at a
        # third to a quarter of rclpy's cost (bench/cdr_codec.py); the topic types are the same
        self.reference_sub = self.create_subscription(
            MultiDOFJointTrajectory, 'reference', self.on_reference, qos.CONTROL, raw=True)
        # No QoS deadline is requested: publishers that offer none (most odometry sources)
        # would not match. A lost publisher is seen through liveliness, stale data by watch.
        self.odom_sub = self.create_subscription(
            Odometry, 'odom', self.on_odometry, qos.odometry(self.settings.odom_reliability),
            raw=True, event_callbacks=SubscriptionEventCallbacks(
                liveliness=self.on_liveliness, incompatible_qos=self.on_incompatible_odometry))
        self.watchdog = self.create_timer(self.loop.watch_period() * 1e-9, self.on_watchdog,
                                          clock=self.wall)
        if self.loop.timer_mode:      # on the node clock: /clock under use_sim_time
            self.ticker = self.create_timer(self.settings.dt, self.on_tick)
        self.add_pre_set_parameters_callback(self.on_pre_set_parameters)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.get_logger().info(f'{self.settings.scheme} FTS law, dt = {self.settings.dt} s, '
                               f'sampling on {self.settings.sampling}')

    def clocks(self) -> tuple[int, int]:
        """(node clock, steady clock) now, ns: the readings the loop is given."""
        return self.get_clock().now().nanoseconds, self.wall.now().nanoseconds

    # -- inputs -----------------------------------------------------------------------------
    def on_reference(self, data: bytes, info: dict):
        """Hand the reference points to the loop; publish what waited for them."""
        self.act(inputs.reference(self.loop, data, *self.clocks(),
                                  info.get('publication_sequence_number')))

    def on_odometry(self, data: bytes, info: dict, drain: bool = True):
        """Hand odom_k to the loop and publish its answer; then the odometry queued since."""
        # the middleware's reception (system clock, ns); an RMW that does not report it gives 0
        arrived = info.get('received_timestamp') or time.time_ns()
        self.act(inputs.odometry(self.loop, data, *self.clocks(), arrived,
                                 info.get('publication_sequence_number')))
        if drain and not self.loop.timer_mode:   # one executor wake for a burst: rclpy's
            self.take_queued_odometry()          # costs ~0.5 ms a message here

    def on_tick(self):
        """Timer sampling: the loop's tick at the node clock."""
        self.take_queued_odometry()
        self.act(self.loop.tick(*self.clocks()))

    def take_queued_odometry(self):
        """
        Take the odometry the middleware holds already (before a tick, or after a sample).

        rclpy's executor runs a ready timer before a ready subscription: so a tick under
        /clock uses the odometry that reached this node before the clock moved. Odometry
        queued means the node fell behind: the reference queued since goes first, else
        those samples would wait for it (at 1 kHz nearly all of them did).
        """
        for i, taken in enumerate(inputs.queued(self.odom_sub)):
            if i == 0:
                for reference in inputs.queued(self.reference_sub):
                    self.on_reference(*reference)
            self.on_odometry(*taken, drain=False)

    def on_watchdog(self):
        """Let the loop look for faults; the status if due (also for an idle controller)."""
        # the outputs nobody reads are not built (a look every watch period: a new reader
        # waits at most that long; force_setpoint always goes out)
        self.readers = {name: pub.get_subscription_count() > 0 for name, pub in (
            ('accel', self.accel_pub), ('certificate', self.certificate_pub),
            ('fields', self.fields_pub))}
        for what, sub in (('odometry', self.odom_sub), ('reference', self.reference_sub)):
            if sub.get_publisher_count() > 1:   # names for the loop's second-source ERROR
                self.loop.publishers[what] = ', '.join(sorted(
                    f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                    for i in self.get_publishers_info_by_topic(sub.topic_name)))
        self.act(self.loop.watch(*self.clocks(), self.odom_sub.get_publisher_count()))
        period = self.loop.watch_period()
        if self.watchdog.timer_period_ns != period:
            self.watchdog.timer_period_ns = period

    def on_incompatible_odometry(self, event):
        policy = qos_policy_name_from_kind(event.last_policy_kind)
        self.act(self.loop.incompatible_odometry(self.odom_sub.topic_name, policy))

    def on_liveliness(self, event):
        if event.alive_count == 0:
            self.act(self.loop.publisher_lost())

    # -- outputs ----------------------------------------------------------------------------
    def act(self, commands):
        """Publish the loop's commands, then its log lines and its status if due."""
        frame = self.settings.world_frame
        for command in commands:
            started = time.time_ns()
            self.force_pub.publish(conversions.force_to_wrench(
                command.force, command.stamp, frame, self.wrench))
            published = time.time_ns()
            if self.readers.get('accel', True):
                self.accel_pub.publish(conversions.acceleration_setpoint(
                    command.acceleration, command.stamp, frame, self.accel))
            out = command.output
            if out is None:
                continue
            law, read = command.kind == 'law', self.readers.get('certificate', True)
            fields = law and self.settings.certificate_fields and self.readers.get('fields', True)
            if read or fields:                    # built only to be read
                certificate = conversions.certificate_message(out, command.stamp, command.rise)
                if read:
                    self.certificate_pub.publish(certificate)
                if fields:
                    self.fields_pub.publish(conversions.certificate_fields_cdr(
                        (*certificate.data, float(norm(out.force))), command.stamp, frame,
                        self.loop.status.level))
            if law:
                self.loop.took(command, started, published,
                               self.get_clock().now().nanoseconds)
                self.flown_latest = (command.stamp, command.position)
        for level, message in self.loop.log:   # (rclpy fixes a call site's severity)
            if level == ERROR:
                self.get_logger().error(message)
            else:
                self.get_logger().warn(message)
        self.loop.log.clear()
        for status in self.loop.diagnostics(self.wall.now().nanoseconds):
            self.diagnostics_pub.publish(conversions.diagnostics(
                f'{self.get_fully_qualified_name()}: FTS law', status.level, status.message,
                conversions.hardware_id(self), {'code': status.code, **status.values}))

    def start_flown_timer(self):
        """(Re)start the wall timer of flown_path at flown_path_period; none at 0."""
        period = self.settings.flown_path_period
        if self.flown_timer is not None:
            if period > 0 and self.flown_timer.timer_period_ns == round(period * 1e9):
                return
            self.destroy_timer(self.flown_timer)
            self.flown_timer = None
        if period > 0:
            self.flown_timer = self.create_timer(period, self.on_flown_timer, clock=self.wall)

    def on_flown_timer(self):
        """Add the last answered position to flown_path (if new) and publish the path."""
        latest = self.flown_latest
        if latest is None or (self.flown and self.flown[-1][0] == latest[0]):
            return
        self.flown.append(latest)
        stamps = np.array([ns for ns, _ in self.flown], dtype=np.int64)  # exact: not floats
        self.flown_pub.publish(conversions.path_cdr(
            stamps, np.array([p for _, p in self.flown]), self.settings.world_frame, latest[0]))

    # -- parameters -------------------------------------------------------------------------
    def on_pre_set_parameters(self, params):
        return as_declared_types(ControllerSettings.table, params)

    def on_set_parameters(self, params):
        """Check a change as a whole, building its law once; refuse it with the reason."""
        result, self.change = changed_settings(self.settings, params, law_from)
        return result

    def on_parameters_set(self, params):
        """Apply the change that :meth:`on_set_parameters` checked."""
        if self.change is None:
            return
        (self.settings, law), self.change = self.change, None
        self.loop.configure(self.settings, law)
        if self.flown.maxlen != self.settings.flown_path_length:
            self.flown = collections.deque(self.flown, maxlen=self.settings.flown_path_length)
        self.start_flown_timer()
        self.watchdog.timer_period_ns = self.loop.watch_period()
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name} = {p.value}' for p in params))


def main(args=None):
    """Entry point of ``fts_controller``."""
    sys.exit(run_node(FTSControllerNode, 'fts_controller', args))


if __name__ == '__main__':
    main()
