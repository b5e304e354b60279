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
lgvi_plant: the LGVI translational simulator; publishes odom and /clock, takes force_setpoint.

Modes
-----
lockstep (default)
    Publish /clock and odom at t_k, wait for the force stamped t_k, step, repeat: the run is
    deterministic and as fast as the loop allows. While it waits it re-sends odom_k every
    0.25 s (wall), so a late subscriber still starts the loop; after ``force_timeout`` s
    without an answer it stops with an error instead of waiting for ever.
realtime
    Step on a wall timer at 1/Δt, holding the last force (zero-order hold). With
    ``wait_for_controller`` (the default) it first publishes the initial state at t = 0
    without stepping, until a force stamped t = 0 answers it: the vehicle does not fall
    before a controller is there.

/clock goes out with every ``clock_decimation``-th sample and with every sample sent again
(heartbeat, re-send), so use_sim_time nodes need not wake at every step: with 10, the
controller and the trajectory publisher see a tick every 10 steps, and the controller takes
t_k from the odometry stamp in any case.

With ``autostart: false`` the plant publishes sample 0 every 0.05 s and applies no force until
its ``~/start`` service (std_srvs/Trigger) is called (then, in realtime with
``wait_for_controller``, it waits for a controller as at start-up); ``dftc_sim`` uses this to
start the run only when its recorder has seen every topic. At ``t_final`` it holds the last
state, deaf to forces, and says so on /diagnostics; ``~/reset`` (std_srvs/Trigger) puts it
back to its initial state at k = 0, so a run can be flown again without restarting a process.
The phases and what to publish when are :class:`dftc_ros.core.phase.PlantRun`'s; this node
decodes, steps the plant and publishes.
"""

from __future__ import annotations

import sys

from dftc_ros.core.errors import DftcError
from dftc_ros.core.phase import CLOCK, FAIL, PlantRun, PUBLISH, RunSettings, STEP
from dftc_ros.core.plant import plant_from
from dftc_ros.core.settings import PlantSettings
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import declare_settings
from dftc_ros.ros.runner import EXIT_OK, run_node, SelfEnding
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg


class LGVIPlantNode(SelfEnding, Node):
    """The simulated vehicle; its clock is the simulation's /clock."""

    def __init__(self, startup=None):
        super().__init__('lgvi_plant')
        self.settings = declare_settings(self, PlantSettings, startup)
        self.plant, self.state = plant_from(self.settings)
        self.run = PlantRun(RunSettings.of(self.settings))
        self.finished = Future()
        self.status = None            # (level, message) last on /diagnostics
        self.odom_msg = Odometry()
        self.odom_pub = self.create_publisher(Odometry, 'odom', qos.CONTROL)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     qos.DIAGNOSTICS)
        self.command_sub = self.create_subscription(
            WrenchStamped, 'force_setpoint', self.on_command, qos.CONTROL, raw=True)  # wire
        self.watch_parameters(lambda new: plant_from(new)[0])
        self.serve()
        if self.settings.mode == 'realtime':
            self.create_timer(self.settings.dt, self.on_step, clock=self.wall)
        self.get_logger().info(
            f'{self.settings.mode} plant: m = {self.settings.mass} kg, '
            f'dt = {self.settings.dt} s, t_final = {self.settings.t_final} s')
        self.act(self.run.begin(self.now()))

    def act(self, action: int):
        """Do what the run asked: publish sample k, /clock, step (again), or stop."""
        while True:
            if action & PUBLISH:
                self.odom_pub.publish(conversions.state_to_odometry(
                    self.state, self.run.t_ns, self.settings.world_frame,
                    self.settings.body_frame, self.odom_msg))
            if action & CLOCK:
                self.clock_pub.publish(conversions.clock(self.run.t_ns))
            if action & FAIL:
                return self.fail(self.run.failure)
            if not action & STEP:
                break
            try:
                self.state = self.plant.step(self.state, self.run.command,
                                             self.run.k * self.settings.dt)
            except DftcError as error:
                return self.fail(f'step {self.run.k}: the vehicle left the envelope: {error}')
            action = self.run.stepped(self.now())
        self.show(self.run.status)

    # -- callbacks --------------------------------------------------------------------------
    def on_command(self, data: bytes):
        """Lockstep: a force stamped t_k advances the plant; realtime: the force to hold."""
        if not self.run.listening:
            return
        try:
            msg = wire.decode(data, wire.WRENCH_STAMPED)
            action = self.run.take(conversions.from_time(msg.header.stamp),
                                   conversions.wrench_to_force(msg), self.now())
        except DftcError as error:
            self.get_logger().warn(f'ignored force setpoint: {error}',
                                   throttle_duration_sec=1.0)
            return
        self.act(action)

    def begin(self):
        """Put the vehicle at its initial state (``~/reset``)."""
        self.state = plant_from(self.settings)[1]

    def report(self, level: int, message: str):
        """Publish the plant's status on /diagnostics (on a change, and once a period)."""
        self.status = (level, message)
        self.diagnostics_pub.publish(conversions.diagnostics(
            f'{self.get_fully_qualified_name()}: LGVI plant', level, message,
            conversions.hardware_id(self), {
                't': self.run.t, 'k': self.run.k, 'phase': self.run.phase,
                'mode': self.settings.mode,
                **({'dropout_end': self.run.settings.dropout[1] * 1e-9}
                   if self.run.dropping else {})}))

    def on_settings(self, plant):
        """Apply checked settings: the plant they built, the run (a new t_final too)."""
        self.plant = plant
        self.run.settings = RunSettings.of(self.settings)


def main(args=None):
    """Entry point of ``lgvi_plant``."""
    code = run_node(LGVIPlantNode, 'lgvi_plant', args)
    sys.exit(code if code != EXIT_OK else 0)


if __name__ == '__main__':
    main()
