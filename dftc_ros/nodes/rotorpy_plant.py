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
rotorpy_plant: rotorpy's quadrotor; takes accel_setpoint (or force_setpoint), publishes odom.

The vehicle is ``rotorpy.vehicles.multirotor.Multirotor`` (motor lag, attitude under rotorpy's
attitude controller, drag), flown through its ``cmd_acc`` (:class:`~dftc_ros.sim.quadrotor.
Quadrotor`): a world-frame acceleration setpoint a (accel_setpoint) becomes cmd_acc = a - g, a
force setpoint F (force_setpoint, ``command: force``) a = F/m + g first. It integrates at steps
of at most ``step``; odometry goes out at ``odom_rate`` with its own stamps (twist in the body
frame, REP-105).

Modes
-----
realtime (default)
    Integrate to the wall clock, holding the latest command; odometry stamped with the node
    clock, as a motion-capture system stamps it (next to ``fts_controller -p
    sampling:=timer``). A command older than ``force_timeout`` is replaced by
    ``stale_command`` (hover: a = 0), with WARN on /diagnostics.
lockstep
    For tests and ``dftc_sim --plant rotorpy``: at every t_k = k·Δt (k ≥ 1) the odometry of
    t_k, then /clock = t_k, then a wait for the command stamped t_k ([0, t_1) at a = 0),
    re-sent while it waits, an error after ``force_timeout``.

The phases (``autostart``, ``wait_for_controller``, ``~/start``, ``~/reset``, finished) are
:class:`dftc_ros.core.phase.PlantRun`'s, as for lgvi_plant.
"""

from __future__ import annotations

import math
import sys

from dftc_ros.core.errors import DftcError
from dftc_ros.core.monitor import ERROR
from dftc_ros.core.phase import CLOCK, FAIL, LATE, PlantRun, PUBLISH, RunSettings, STEP
from dftc_ros.core.settings import RotorpyPlantSettings
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import declare_settings
from dftc_ros.ros.runner import EXIT_OK, run_node, SelfEnding
from dftc_ros.sim.extras import MissingExtraError
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

try:  # rotorpy is optional: without it, main() says in one line how to get it
    from dftc_ros.sim.quadrotor import GRAVITY
    from dftc_ros.sim.rotorpy_vehicle import PlantVehicle
except MissingExtraError as error:
    MISSING = error
else:
    MISSING = None


class RotorpyPlantNode(SelfEnding, Node):
    """rotorpy's quadrotor as a ROS 2 plant: commands in, odometry (and /clock) out."""

    def __init__(self, startup=None):
        super().__init__('rotorpy_plant')
        self.settings = s = declare_settings(self, RotorpyPlantSettings, startup)
        self.run = PlantRun(RunSettings.of(s))
        self.finished, self.status = Future(), None
        self.odom_msg = Odometry()
        self.odom_pub = self.create_publisher(Odometry, 'odom', qos.CONTROL)
        self.clock_pub = (self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
                          if s.mode == 'lockstep' else None)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     qos.DIAGNOSTICS)
        accel = s.command == 'accel'
        self.command_sub = self.create_subscription(
            Vector3Stamped if accel else WrenchStamped, f'{s.command}_setpoint',
            self.on_command, qos.CONTROL, raw=not accel)
        self.watch_parameters()
        self.serve()
        if s.mode == 'realtime':
            self.create_timer(1.0 / s.odom_rate, self.on_step, clock=self.wall)
        self.begin()
        self.get_logger().info(
            f'{s.mode} rotorpy {s.vehicle}: m = {self.vehicle.quad.mass} kg, largest thrust '
            f'{self.vehicle.quad.max_thrust:.2f} N, step {s.step} s, odom at {s.odom_rate:g} Hz, '
            f'command from {self.command_sub.topic_name}; give fts_controller mass = '
            f'{self.vehicle.quad.mass}, gravity = {GRAVITY.tolist()}')
        self.act(self.run.begin(self.now()))

    def begin(self):
        """Put the vehicle at its initial state (start-up, ``~/reset``)."""
        self.vehicle = PlantVehicle(self.settings)
        # realtime: odometry on the node clock, the steady clock moved by their offset now
        self.offset = self.get_clock().now().nanoseconds - self.now()

    def publish(self, ns: int, clock: bool = False):
        """Publish the odometry of plant time ``ns`` (and /clock = ``ns`` if ``clock``)."""
        s, stamp = self.vehicle.quad.state, self.run.stamp(ns, self.now())
        self.odom_pub.publish(conversions.pose_twist_to_odometry(
            s.position, s.velocity, s.attitude, s.body_rates,
            stamp if self.run.settings.on_grid else stamp + self.offset,
            self.settings.world_frame, self.settings.body_frame, self.odom_msg))
        self.vehicle.last_odom_ns = ns
        if clock:
            self.clock_pub.publish(conversions.clock(ns))

    def act(self, action: int, stepped: bool = False):
        """Do what the run asked: publish (a sample out on the way is not sent twice), fly."""
        if action & PUBLISH and not (stepped and self.vehicle.last_odom_ns == self.run.t_ns):
            self.publish(self.run.t_ns, action & CLOCK)
        elif action & CLOCK:
            self.clock_pub.publish(conversions.clock(self.run.t_ns))
        if action & FAIL:
            return self.fail(self.run.failure)
        if action & LATE:
            self.get_logger().warn(f'{self.run.skipped_ns * 1e-9:.2f} s behind the wall clock: '
                                   'skipping ahead', throttle_duration_sec=5.0)
        if action & STEP:
            try:
                self.vehicle.fly(self.run.command, self.run.t_ns, self.run.target_ns,
                                 self.publish)
            except DftcError as error:
                return self.fail(str(error))
            if self.vehicle.refusal:
                self.get_logger().error(self.vehicle.refusal, throttle_duration_sec=1.0)
            return self.act(self.run.stepped(self.now()), stepped=True)
        refused = self.vehicle.refusal           # ERROR while a refused command is replaced
        self.show((ERROR, refused) if refused else self.run.status)

    # -- callbacks --------------------------------------------------------------------------
    def on_command(self, msg):
        """Take a command; in lockstep the one stamped t_k advances the plant."""
        if not self.run.listening:
            return
        try:
            if self.settings.command == 'accel':
                a, stamp = conversions.vector_of(msg, 'accel setpoint'), msg.header.stamp
            else:
                wrench = wire.decode(msg, wire.WRENCH_STAMPED)
                a = conversions.wrench_to_force(wrench) / self.vehicle.quad.mass + GRAVITY
                stamp = wrench.header.stamp
            action = self.run.take(conversions.from_time(stamp), a, self.now())
        except DftcError as error:
            self.get_logger().warn(f'ignored command: {error}', throttle_duration_sec=1.0)
            return
        self.act(action)

    def report(self, level: int, message: str):
        """Publish the plant's status on /diagnostics (on a change, and once a period)."""
        self.status = (level, message)
        self.diagnostics_pub.publish(conversions.diagnostics(
            f'{self.get_fully_qualified_name()}: rotorpy {self.settings.vehicle}', level,
            message, conversions.hardware_id(self),
            {'t': self.run.t, 'phase': self.run.phase, 'mode': self.settings.mode,
             'tilt_deg': math.degrees(self.vehicle.quad.state.tilt),
             'time_saturated': self.vehicle.saturated,
             'real_time_factor': self.run.real_time_factor}))


def main(args=None):
    """Entry point of ``rotorpy_plant``."""
    if MISSING:
        print(f'rotorpy_plant: {MISSING}', file=sys.stderr)
        sys.exit(2)
    code = run_node(RotorpyPlantNode, 'rotorpy_plant', args)
    sys.exit(code if code != EXIT_OK else 0)


if __name__ == '__main__':
    main()
