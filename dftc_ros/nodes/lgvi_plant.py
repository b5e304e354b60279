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
    ``wait_for_controller`` (the default) it first publishes the initial state at t = 0 at
    that rate without stepping, until a force stamped t = 0 answers it: the vehicle does not
    fall before a controller is there.

/clock goes out with every ``clock_decimation``-th sample and with every sample sent again
(heartbeat, re-send), so use_sim_time nodes need not wake at every step: with 10, the
controller and the trajectory publisher see a tick every 10 steps, and the controller takes
t_k from the odometry stamp in any case.

With ``autostart: false`` the plant publishes sample 0 every 0.05 s and applies no force until
its ``~/start`` service (std_srvs/Trigger) is called; ``dftc_sim`` uses this to start the run
only when its recorder has seen every topic. At ``t_final`` it holds the last state and says so
on /diagnostics; ``~/reset`` (std_srvs/Trigger) puts it back to its initial state at k = 0
(with ``autostart: false``, waiting for ``~/start`` again), so a run can be flown again without
restarting a process. Its /diagnostics status (OK, WARN on stale force setpoints, ERROR just
before it stops on a failure) names the phase: waiting for ~/start, waiting for a controller,
running, finished.
"""

from __future__ import annotations

import sys

from dftc_ros.core.errors import DftcError
from dftc_ros.core.monitor import OK, WARN
from dftc_ros.core.plant import plant_from
from dftc_ros.core.settings import PlantSettings, steps_for
from dftc_ros.core.timing import dt_nanoseconds, sample_index, sample_stamp
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import as_declared_types, changed_settings, declare_settings
from dftc_ros.ros.runner import EXIT_OK, run_node, SelfEnding
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

RESEND_PERIOD = 0.25  # s, wall time
HEARTBEAT_PERIOD = 0.05  # s, wall time: sample 0 while waiting for ~/start
DIAGNOSTICS_PERIOD = 1.0  # s, wall time

#: The phases of a run, as /diagnostics and the log name them.
WAITING_FOR_START = 'waiting for ~/start'
WAITING_FOR_CONTROLLER = 'waiting for a controller'
RUNNING = 'running'
FINISHED = 'finished'


class LGVIPlantNode(SelfEnding, Node):
    """The simulated vehicle; its clock is the simulation's /clock."""

    def __init__(self, startup=None):
        super().__init__('lgvi_plant')
        self.settings = declare_settings(self, PlantSettings, startup)
        self.plant, self.state = plant_from(self.settings)
        self.dt_ns = dt_nanoseconds(self.settings.dt)
        self.last_step = self.steps(self.settings)
        self.k = 0
        self.phase = RUNNING
        self.force = (0.0, 0.0, 0.0)  # realtime: held until the first setpoint arrives
        self.change = None            # (settings, plant) checked by on_set_parameters
        self.finished = Future()
        self.status = None            # (level, message) last on /diagnostics
        self.odom_msg = Odometry()
        self.odom_pub = self.create_publisher(Odometry, 'odom', qos.CONTROL)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     qos.DIAGNOSTICS)
        self.force_sub = self.create_subscription(
            WrenchStamped, 'force_setpoint', self.on_force, qos.CONTROL, raw=True)  # wire
        self.add_pre_set_parameters_callback(self.on_pre_set_parameters)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.wall = wall
        self.waiting_since = wall.now()
        self.last_force_time = wall.now()
        self.stale = False
        self.waiting_ticks = 0
        self.controllers = 0
        if self.settings.mode == 'lockstep':
            self.timer = self.create_timer(RESEND_PERIOD, self.on_resend, clock=wall)
        else:
            self.timer = self.create_timer(self.settings.dt, self.on_realtime_tick, clock=wall)
        # Until ~/start, sample 0 goes out as a heartbeat: the loop answers it (the force is
        # not applied), so whoever records the run can see every topic flow before it starts,
        # and misses nothing.
        self.heartbeat = self.create_timer(HEARTBEAT_PERIOD, self.publish_sample, clock=wall,
                                           autostart=False)
        self.diagnostics_timer = self.create_timer(DIAGNOSTICS_PERIOD, self.on_diagnostics,
                                                   clock=wall)
        self.start_srv = self.create_service(Trigger, '~/start', self.on_start)
        self.reset_srv = self.create_service(Trigger, '~/reset', self.on_reset)
        self.get_logger().info(
            f'{self.settings.mode} plant: m = {self.settings.mass} kg, '
            f'dt = {self.settings.dt} s, t_final = {self.settings.t_final} s')
        self.begin()

    # -- the phases of a run ----------------------------------------------------------------
    def begin(self):
        """
        Start a run at k = 0 from the initial state: wait for ~/start or a controller, or run.

        Called at start-up and by ``~/reset``.
        """
        self.k = 0
        self.state = plant_from(self.settings)[1]
        self.force = (0.0, 0.0, 0.0)
        self.stale = False
        self.waiting_ticks = 0
        self.waiting_since = self.last_force_time = self.wall.now()
        if not self.settings.autostart:
            self.phase = WAITING_FOR_START
            self.get_logger().info('waiting for ~/start: publishing the initial state at '
                                   't = 0 s without stepping')
        elif self.settings.mode == 'realtime' and self.settings.wait_for_controller:
            self.phase = WAITING_FOR_CONTROLLER
            self.get_logger().info(
                'waiting for a controller: publishing the initial state at t = 0 s without '
                'stepping until a force_setpoint stamped t = 0 answers it (wait_for_controller)')
        else:
            self.phase = RUNNING
        self.timer.reset()
        if self.phase == WAITING_FOR_START:
            self.heartbeat.reset()
        else:
            self.heartbeat.cancel()
        self.publish_sample()
        self.report_phase()

    def on_start(self, request, response):
        """~/start: begin the run (for ``autostart: false``)."""
        response.success = self.phase == WAITING_FOR_START
        if self.phase == FINISHED:
            response.message = (f'finished at t = {self.t():.6f} s: call ~/reset to run again'
                                + ('' if self.settings.autostart else ', then ~/start'))
        elif not response.success:
            response.message = f'already started ({self.phase})'
        else:
            response.message = 'started'
            self.heartbeat.cancel()
            self.phase = RUNNING
            self.waiting_since = self.last_force_time = self.wall.now()
            self.publish_sample()
            self.report_phase()
        return response

    def on_reset(self, request, response):
        """~/reset: back to the initial state at k = 0, as at start-up."""
        was = f'{self.phase} at t = {self.t():.6f} s'
        self.begin()
        self.get_logger().info(f'reset ({was}): k = 0, initial state')
        response.success = True
        response.message = f'reset to t = 0 s from {was}; now {self.phase}'
        return response

    # -- publishing -------------------------------------------------------------------------
    def t(self) -> float:
        """t_k of the current sample, s."""
        return sample_stamp(self.k, self.dt_ns) * 1e-9

    def publish_sample(self, clock: bool = True):
        """Publish odom for the current sample k, and /clock if ``clock`` (``True``: always)."""
        ns = sample_stamp(self.k, self.dt_ns)
        if clock:
            self.clock_pub.publish(conversions.clock(ns))
        self.odom_pub.publish(conversions.state_to_odometry(
            self.state, ns, self.settings.world_frame, self.settings.body_frame,
            self.odom_msg))

    def advance(self, force):
        """Apply F_k for one step, publish sample k+1; finish after the last step."""
        try:
            self.state = self.plant.step(self.state, force, self.k * self.settings.dt)
        except DftcError as error:
            self.fail(f'step {self.k}: the vehicle left the envelope: {error}')
            return
        self.k += 1
        self.waiting_since = self.wall.now()
        last = self.last_step is not None and self.k >= self.last_step
        self.publish_sample(last or self.k % self.settings.clock_decimation == 0)
        if last:
            self.get_logger().info(f'reached t_final = {self.settings.t_final} s '
                                   f'after {self.k} steps; holding the last state '
                                   '(~/reset runs again)')
            self.timer.cancel()
            self.phase = FINISHED
            self.report_phase()

    # -- callbacks --------------------------------------------------------------------------
    def on_force(self, data: bytes):
        """Lockstep: a force stamped t_k advances the plant; realtime: the force to hold."""
        try:
            msg = wire.decode(data, wire.WRENCH_STAMPED)
            force = conversions.wrench_to_force(msg)
            k = sample_index(conversions.from_time(msg.header.stamp), self.dt_ns)
        except DftcError as error:
            self.get_logger().warn(f'ignored force setpoint: {error}',
                                   throttle_duration_sec=1.0)
            return
        if self.phase == FINISHED:
            return
        if self.settings.mode == 'realtime':
            self.force = force
            self.last_force_time = self.wall.now()
            if self.phase == WAITING_FOR_CONTROLLER and k == self.k:
                self.phase = RUNNING
                self.get_logger().info(f'a controller answered t = {self.t():.6f} s: stepping')
                self.report_phase()
            elif self.stale:
                self.stale = False
                self.get_logger().info('force setpoints are back')
                self.report_phase()
            return
        if k != self.k or self.phase != RUNNING:
            return  # a duplicate, late or early answer: not the one the plant waits for
        self.advance(force)

    def on_resend(self):
        """Lockstep: re-send odom_k while waiting; give up after force_timeout."""
        if self.phase != RUNNING:
            return
        controllers = self.force_sub.get_publisher_count()
        if controllers != self.controllers:  # a controller came (or went): count from now
            self.controllers = controllers
            self.waiting_since = self.wall.now()
        waited = (self.wall.now() - self.waiting_since).nanoseconds * 1e-9
        if waited > self.settings.force_timeout:
            why = ('no node publishes force_setpoint here (is fts_controller running, in '
                   'this namespace and ROS_DOMAIN_ID?)' if controllers == 0 else
                   f'{controllers} publisher(s) of force_setpoint, none answered: a controller '
                   'answers only odometry it has a reference for (its /diagnostics says what '
                   'it waits for)')
            self.fail(f'no force_setpoint for t = {self.t():.6f} s (step {self.k}) within '
                      f'force_timeout = {self.settings.force_timeout} s: {why}; stopping')
            return
        self.publish_sample()

    def on_realtime_tick(self):
        """Realtime: step with the last force held (zero-order hold), or stale_force."""
        if self.phase == WAITING_FOR_CONTROLLER:
            self.waiting_ticks += 1
            self.publish_sample(self.waiting_ticks % self.settings.clock_decimation == 0)
            return
        if self.phase != RUNNING:
            return
        age = (self.wall.now() - self.last_force_time).nanoseconds * 1e-9
        force = self.force
        if age > self.settings.force_timeout:
            if not self.stale:
                self.stale = True
                self.get_logger().warn(
                    f'no force setpoint for {age:.2f} s (force_timeout '
                    f'{self.settings.force_timeout} s): applying stale_force = '
                    f'{self.settings.stale_force}')
                self.report_phase()
            if self.settings.stale_force == 'zero':
                force = (0.0, 0.0, 0.0)
        self.advance(force)

    # -- diagnostics ------------------------------------------------------------------------
    def report_phase(self):
        """Put the phase of the run on /diagnostics (and the reason, when not plain OK)."""
        if self.phase == FINISHED:
            self.report(OK, f'finished at t = {self.t():.6f} s; holding the last state '
                            '(~/reset runs again)')
        elif self.phase == RUNNING and self.stale:
            self.report(WARN, f'running; no force_setpoint for more than force_timeout = '
                              f'{self.settings.force_timeout} s: applying stale_force = '
                              f'{self.settings.stale_force}')
        elif self.phase == WAITING_FOR_CONTROLLER:
            self.report(OK, 'waiting for a controller: publishing the initial state at t = 0 '
                            's without stepping until a force_setpoint stamped t = 0 answers it')
        elif self.phase == WAITING_FOR_START:
            self.report(OK, 'waiting for ~/start: publishing the initial state at t = 0 s')
        else:
            self.report(OK, RUNNING)

    def report(self, level: int, message: str):
        """Publish the plant's status on /diagnostics (on a change, and once a period)."""
        self.status = (level, message)
        self.diagnostics_pub.publish(conversions.diagnostics(
            f'{self.get_fully_qualified_name()}: LGVI plant', level, message,
            self.get_namespace(),
            {'t': self.t(), 'k': self.k, 'phase': self.phase, 'mode': self.settings.mode},
            self.get_clock().now().to_msg()))

    # -- parameters -------------------------------------------------------------------------
    def on_pre_set_parameters(self, params):
        return as_declared_types(PlantSettings.table, params)

    def on_set_parameters(self, params):
        """Check a change as a whole, building its plant once; refuse it with the reason."""
        result, self.change = changed_settings(self.settings, params,
                                               lambda new: plant_from(new)[0])
        return result

    def on_parameters_set(self, params):
        """Apply the change that :meth:`on_set_parameters` checked (a new t_final too)."""
        if self.change is None:
            return
        (self.settings, self.plant), self.change = self.change, None
        self.last_step = self.steps(self.settings)

    @staticmethod
    def steps(settings) -> int | None:
        """Return the step after which the run ends, or None for ``t_final`` 0 (until stopped)."""
        return steps_for(settings.t_final, settings.dt) if settings.t_final > 0 else None


def main(args=None):
    """Entry point of ``lgvi_plant``."""
    code = run_node(LGVIPlantNode, 'lgvi_plant', args)
    sys.exit(code if code != EXIT_OK else 0)


if __name__ == '__main__':
    main()
