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

The vehicle is ``rotorpy.vehicles.multirotor.Multirotor`` (rotor speeds with a motor lag,
attitude dynamics under rotorpy's attitude controller, drag), flown through its ``cmd_acc``
abstraction by :class:`dftc_ros.sim.quadrotor.Quadrotor`: a world-frame acceleration setpoint
a (accel_setpoint, geometry_msgs/Vector3Stamped) becomes cmd_acc = a - g; a force setpoint F
(force_setpoint, geometry_msgs/WrenchStamped, with ``command: force``) becomes a = F/m + g
first, with the vehicle's mass m. It integrates at steps of at most ``step`` and publishes
nav_msgs/Odometry at ``odom_rate`` with its own stamps: the true position and attitude, the
twist in the body frame (REP-105), the body rates as the angular twist.

Modes
-----
realtime (default)
    Integrate to the wall clock on a timer at ``odom_rate``, holding the latest command;
    odometry is stamped with the node clock (the time the state is at), as a motion-capture
    system or an autopilot's estimator would stamp it. Run it next to ``fts_controller -p
    sampling:=timer``. With ``wait_for_controller`` it publishes the initial state without
    integrating until a first command comes. A command older than ``force_timeout`` is
    replaced by ``stale_command`` (hover: a = 0), with WARN on /diagnostics.
lockstep
    Deterministic, for tests and ``dftc_sim --plant rotorpy``: simulated time on /clock. At
    every controller tick t_k = k·Δt (Δt = ``dt``, k ≥ 1) it publishes the odometry of t_k,
    then /clock = t_k, and waits for the command stamped t_k; it then integrates to t_{k+1},
    publishing odometry on the way. Before the first tick (a controller on a timer answers
    first at t_1) it holds a = 0, the hover thrust. While it waits it re-sends odometry and
    /clock every 0.25 s (wall); after ``force_timeout`` s without the answer it stops with an
    error.

``autostart: false`` holds the vehicle at t = 0, publishing its state (and /clock in lockstep)
until the ``~/start`` service (std_srvs/Trigger) is called; ``~/reset`` flies the run again
from the initial state. /diagnostics says the phase, the time and the rotor saturation.
"""

from __future__ import annotations

import math
import sys

from dftc_ros.core.errors import DftcError
from dftc_ros.core.monitor import OK, WARN
from dftc_ros.core.settings import RotorpyPlantSettings, steps_for
from dftc_ros.core.timing import dt_nanoseconds, sample_stamp
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import as_declared_types, changed_settings, declare_settings
from dftc_ros.ros.runner import EXIT_OK, run_node, SelfEnding
from dftc_ros.sim.quadrotor import GRAVITY, Quadrotor, Wind
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

RESEND_PERIOD = 0.25  # s, wall time: lockstep re-sends while it waits
HEARTBEAT_PERIOD = 0.05  # s, wall time: the initial state while waiting for ~/start
DIAGNOSTICS_PERIOD = 1.0  # s, wall time
MAX_CATCH_UP = 0.1  # s: realtime integrates at most this much per timer tick (then drops)

WAITING_FOR_START = 'waiting for ~/start'
WAITING_FOR_CONTROLLER = 'waiting for a controller'
RUNNING = 'running'
FINISHED = 'finished'


def quadrotor_of(settings) -> Quadrotor:
    """Return rotorpy's vehicle of a ``RotorpyPlantSettings`` at its initial state."""
    wind = Wind(settings.wind, settings.wind_velocity, settings.wind_sigma,
                settings.wind_altitude, settings.wind_seed)
    return Quadrotor(settings.vehicle, settings.step, wind, settings.t_final or 10.0,
                     settings.initial_position, settings.initial_velocity, settings.aero)


class RotorpyPlantNode(SelfEnding, Node):
    """rotorpy's quadrotor as a ROS 2 plant: commands in, odometry (and /clock) out."""

    def __init__(self, startup=None):
        super().__init__('rotorpy_plant')
        self.settings = declare_settings(self, RotorpyPlantSettings, startup)
        self.lockstep = self.settings.mode == 'lockstep'
        self.dt_ns = dt_nanoseconds(self.settings.dt)
        self.odom_period_ns = max(1, round(1e9 / self.settings.odom_rate))
        self.change = None
        self.finished = Future()
        self.status = None
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.odom_msg = Odometry()
        self.odom_pub = self.create_publisher(Odometry, 'odom', qos.CONTROL)
        self.clock_pub = (self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
                          if self.lockstep else None)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     qos.DIAGNOSTICS)
        if self.settings.command == 'accel':
            self.command_sub = self.create_subscription(
                Vector3Stamped, 'accel_setpoint', self.on_command, qos.CONTROL)
        else:
            self.command_sub = self.create_subscription(
                WrenchStamped, 'force_setpoint', self.on_command, qos.CONTROL, raw=True)
        self.add_pre_set_parameters_callback(self.on_pre_set_parameters)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        period = RESEND_PERIOD if self.lockstep else 1.0 / self.settings.odom_rate
        self.timer = self.create_timer(period, self.on_timer, clock=self.wall)
        self.heartbeat = self.create_timer(HEARTBEAT_PERIOD, self.publish_state,
                                           clock=self.wall, autostart=False)
        self.diagnostics_timer = self.create_timer(DIAGNOSTICS_PERIOD, self.on_diagnostics,
                                                   clock=self.wall)
        self.start_srv = self.create_service(Trigger, '~/start', self.on_start)
        self.reset_srv = self.create_service(Trigger, '~/reset', self.on_reset)
        self.begin()
        self.get_logger().info(
            f'{self.settings.mode} rotorpy {self.settings.vehicle}: m = {self.quad.mass} kg, '
            f'largest thrust {self.quad.max_thrust:.2f} N, step {self.settings.step} s, odom '
            f'at {self.settings.odom_rate:g} Hz, command from '
            f'{self.command_sub.topic_name}; give fts_controller mass = {self.quad.mass}, '
            f'gravity = {GRAVITY.tolist()}')

    # -- the phases of a run ----------------------------------------------------------------
    def begin(self):
        """Start a run from the initial state at t = 0 (start-up and ``~/reset``)."""
        self.quad = quadrotor_of(self.settings)
        self.mass = self.quad.mass
        self.command = np.zeros(3)   # a = 0: the hover thrust, until a command comes
        self.k = 0                   # lockstep: the tick t_k the plant is at
        self.ns = 0                  # the plant's time, ns
        self.last_odom_ns = None
        self.last_command = self.wall.now()
        self.waiting_since = self.wall.now()
        self.started_at = None       # realtime: the node clock at t = 0 (ns), for stamps
        self.started_steady = None   # realtime: the steady clock then (ns), for integrating
        self.stale = False
        self.saturated = 0.0
        self.controllers = 0
        if not self.settings.autostart:
            self.phase = WAITING_FOR_START
        elif not self.lockstep and self.settings.wait_for_controller:
            self.phase = WAITING_FOR_CONTROLLER
        else:
            self.phase = RUNNING
        self.timer.reset()
        if self.phase == RUNNING:
            self.start_running()
        else:
            self.heartbeat.reset()
            self.publish_state()
        self.report_phase()

    def start_running(self):
        self.phase = RUNNING
        self.heartbeat.cancel()
        self.waiting_since = self.last_command = self.wall.now()
        if self.lockstep:
            self.publish_state()
            self.advance_to_next_tick()   # [0, t_1) at hover: no tick at t_0
        else:
            self.started_at = self.get_clock().now().nanoseconds
            self.started_steady = self.wall.now().nanoseconds
            self.publish_state()

    def on_start(self, request, response):
        response.success = self.phase == WAITING_FOR_START
        if self.phase == FINISHED:
            response.message = 'finished: call ~/reset to run again'
        elif not response.success:
            response.message = f'already started ({self.phase})'
        else:
            response.message = 'started'
            if not self.lockstep and self.settings.wait_for_controller:
                self.phase = WAITING_FOR_CONTROLLER
            else:
                self.start_running()
            self.report_phase()
        return response

    def on_reset(self, request, response):
        was = f'{self.phase} at t = {self.ns * 1e-9:.6f} s'
        self.begin()
        response.success = True
        response.message = f'reset to t = 0 s from {was}; now {self.phase}'
        self.get_logger().info(response.message)
        return response

    # -- publishing -------------------------------------------------------------------------
    def stamp(self, ns: int) -> int:
        """
        Return the stamp of plant time ``ns``: itself in lockstep, on the node clock else.

        In realtime the vehicle waiting at its initial state is stamped now.
        """
        if self.lockstep:
            return ns
        if self.started_at is None:
            return self.get_clock().now().nanoseconds
        return self.started_at + ns

    def publish_state(self):
        """Publish the odometry of the plant's time (and /clock in lockstep)."""
        s = self.quad.state
        self.odom_pub.publish(conversions.pose_twist_to_odometry(
            s.position, s.velocity, s.attitude, s.body_rates, self.stamp(self.ns),
            self.settings.world_frame, self.settings.body_frame, self.odom_msg))
        self.last_odom_ns = self.ns
        if self.lockstep:
            self.clock_pub.publish(conversions.clock(self.ns))

    def on_step(self, start_ns: int, span_ns: int):
        """Return the ``on_step`` of a hold from ``start_ns`` over ``span_ns``: odometry due."""
        def step(i, n):
            ns = start_ns + span_ns * i // n
            if ns // self.odom_period_ns > self.last_odom_ns // self.odom_period_ns:
                s = self.quad.state
                self.odom_pub.publish(conversions.pose_twist_to_odometry(
                    s.position, s.velocity, s.attitude, s.body_rates, self.stamp(ns),
                    self.settings.world_frame, self.settings.body_frame, self.odom_msg))
                self.last_odom_ns = ns
        return step

    def hold(self, span_ns: int) -> bool:
        """Fly the command for ``span_ns``; False (and stop) if the vehicle is lost."""
        start = self.ns
        try:
            held = self.quad.hold(self.command, span_ns * 1e-9, self.on_step(start, span_ns))
        except (DftcError, ValueError, FloatingPointError) as error:
            self.fail(f'the vehicle was lost at t = {start * 1e-9:.3f} s: {error}')
            return False
        self.ns = start + span_ns
        self.saturated += held.time_saturated
        s = self.quad.state
        if not (np.isfinite(s.position).all() and np.isfinite(s.velocity).all()):
            self.fail(f'the vehicle was lost at t = {self.ns * 1e-9:.3f} s: its state is not '
                      'finite')
            return False
        return True

    def advance_to_next_tick(self):
        """Lockstep: integrate to t_{k+1}, publish its odometry and /clock, wait there."""
        if not self.hold(sample_stamp(self.k + 1, self.dt_ns) - self.ns):
            return
        self.k += 1
        self.waiting_since = self.wall.now()
        if self.ns != self.last_odom_ns:
            self.publish_state()          # the odometry of t_k always goes out before /clock
        else:
            self.clock_pub.publish(conversions.clock(self.ns))
        last = self.last_step()
        if last is not None and self.k >= last:
            self.phase = FINISHED
            self.get_logger().info(f'reached t_final = {self.settings.t_final} s; holding the '
                                   'last state (~/reset runs again)')
            self.report_phase()

    def last_step(self) -> int | None:
        if not self.settings.t_final > 0.0:
            return None
        return steps_for(self.settings.t_final, self.settings.dt)

    # -- callbacks --------------------------------------------------------------------------
    def on_command(self, msg):
        """Take a command; in lockstep the one stamped t_k advances the plant."""
        try:
            if self.settings.command == 'accel':
                a = conversions.vector_of(msg, 'accel setpoint')
                stamp = conversions.from_time(msg.header.stamp)
            else:
                wrench = wire.decode(msg, wire.WRENCH_STAMPED)
                a = conversions.wrench_to_force(wrench) / self.mass + GRAVITY
                stamp = conversions.from_time(wrench.header.stamp)
        except DftcError as error:
            self.get_logger().warn(f'ignored command: {error}', throttle_duration_sec=1.0)
            return
        if self.phase == FINISHED:
            return
        if self.lockstep:
            if self.phase == RUNNING and stamp == self.ns:
                self.command = a
                self.advance_to_next_tick()
            return
        self.command = a
        self.last_command = self.wall.now()
        if self.phase == WAITING_FOR_CONTROLLER:
            self.get_logger().info('a controller answered: integrating')
            self.start_running()
            self.report_phase()
        elif self.stale:
            self.stale = False
            self.get_logger().info('commands are back')
            self.report_phase()

    def on_timer(self):
        if self.phase != RUNNING:
            return
        if self.lockstep:
            self.resend()
        else:
            self.realtime_tick()

    def resend(self):
        """Lockstep: re-send odometry and /clock of t_k while waiting; give up after a while."""
        controllers = self.command_sub.get_publisher_count()
        if controllers != self.controllers:
            self.controllers = controllers
            self.waiting_since = self.wall.now()
        waited = (self.wall.now() - self.waiting_since).nanoseconds * 1e-9
        if waited > self.settings.force_timeout:
            why = (f'no node publishes {self.command_sub.topic_name}' if controllers == 0
                   else f'{controllers} publisher(s), none answered (is fts_controller on '
                        'sampling:=timer with use_sim_time, and the same dt?)')
            self.fail(f'no command stamped t = {self.ns * 1e-9:.6f} s within force_timeout = '
                      f'{self.settings.force_timeout} s: {why}; stopping')
            return
        self.publish_state()

    def realtime_tick(self):
        """Realtime: integrate up to the node clock (whole steps), holding the command."""
        age = (self.wall.now() - self.last_command).nanoseconds * 1e-9
        if age > self.settings.force_timeout:
            if not self.stale:
                self.stale = True
                self.get_logger().warn(f'no command for {age:.2f} s (force_timeout '
                                       f'{self.settings.force_timeout} s): applying '
                                       f'stale_command = {self.settings.stale_command}')
                self.report_phase()
            if self.settings.stale_command == 'hover':
                self.command = np.zeros(3)
        step_ns = dt_nanoseconds(self.settings.step)
        # integrate to the steady clock (a step of the system clock neither freezes nor
        # rushes the vehicle); the stamps are the node clock's at t = 0 plus the plant's time
        due = self.wall.now().nanoseconds - self.started_steady
        behind = due - self.ns
        if behind > MAX_CATCH_UP * 1e9:      # the machine stalled: do not fly it all at once
            self.get_logger().warn(f'{behind * 1e-9:.2f} s behind the wall clock: skipping '
                                   'ahead', throttle_duration_sec=5.0)
            self.started_steady += behind - step_ns
            self.started_at += behind - step_ns
            behind = step_ns
        steps = behind // step_ns
        if steps < 1:
            return
        if not self.hold(steps * step_ns):
            return
        if self.last_odom_ns != self.ns:
            self.publish_state()
        last = self.settings.t_final
        if last > 0.0 and self.ns >= round(last * 1e9):
            self.phase = FINISHED
            self.report_phase()

    # -- diagnostics ------------------------------------------------------------------------
    def report_phase(self):
        if self.phase == RUNNING and self.stale:
            self.report(WARN, f'running; no command for more than force_timeout = '
                              f'{self.settings.force_timeout} s: applying stale_command = '
                              f'{self.settings.stale_command}')
        elif self.phase == FINISHED:
            self.report(OK, f'finished at t = {self.ns * 1e-9:.6f} s; holding the last state '
                            '(~/reset runs again)')
        else:
            self.report(OK, self.phase)

    def report(self, level: int, message: str):
        self.status = (level, message)
        s = self.quad.state
        self.diagnostics_pub.publish(conversions.diagnostics(
            f'{self.get_fully_qualified_name()}: rotorpy {self.settings.vehicle}', level,
            message, self.get_namespace(),
            {'t': self.ns * 1e-9, 'phase': self.phase, 'mode': self.settings.mode,
             'tilt_deg': math.degrees(s.tilt), 'time_saturated': self.saturated},
            self.get_clock().now().to_msg()))

    # -- parameters -------------------------------------------------------------------------
    def on_pre_set_parameters(self, params):
        return as_declared_types(RotorpyPlantSettings.table, params)

    def on_set_parameters(self, params):
        result, self.change = changed_settings(self.settings, params, lambda new: None)
        return result

    def on_parameters_set(self, params):
        if self.change is None:
            return
        (self.settings, _), self.change = self.change, None


def main(args=None):
    """Entry point of ``rotorpy_plant``."""
    code = run_node(RotorpyPlantNode, 'rotorpy_plant', args)
    sys.exit(code if code != EXIT_OK else 0)


if __name__ == '__main__':
    main()
