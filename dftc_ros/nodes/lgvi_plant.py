"""lgvi_plant: the LGVI translational simulator; publishes odom and /clock, takes force_setpoint.

Modes
-----
lockstep (default)
    Publish /clock and odom at t_k, wait for the force stamped t_k, step, repeat: the run is
    deterministic and as fast as the loop allows. While it waits it re-sends odom_k every
    0.25 s (wall), so a late subscriber still starts the loop; after ``force_timeout`` s
    without an answer it stops with an error instead of waiting for ever.
realtime
    Step on a wall timer at 1/Δt, holding the last force (zero-order hold).

/clock goes out with every ``clock_decimation``-th sample and with every sample sent again
(heartbeat, re-send), so use_sim_time nodes need not wake at every step: with 10, the
controller and the trajectory publisher see a tick every 10 steps, and the controller takes
t_k from the odometry stamp in any case.

With ``autostart: false`` the plant publishes sample 0 every 0.05 s and applies no force until
its ``~/start`` service (std_srvs/Trigger) is called; ``dftc_sim`` uses this to start the run
only when its recorder has seen every topic.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from dftc_ros.core.errors import DftcError
from dftc_ros.core.plant import plant_from
from dftc_ros.core.settings import PlantSettings, steps_for
from dftc_ros.core.timing import dt_nanoseconds, sample_index, sample_stamp
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import as_declared_types, changed_settings, declare_settings
from dftc_ros.ros.runner import EXIT_FAILED, EXIT_OK, run_node

RESEND_PERIOD = 0.25  # s, wall time
HEARTBEAT_PERIOD = 0.05  # s, wall time: sample 0 while waiting for ~/start


class LGVIPlantNode(Node):
    """The simulated vehicle; its clock is the simulation's /clock."""

    def __init__(self, startup=None):
        super().__init__('lgvi_plant')
        self.settings = declare_settings(self, PlantSettings, startup)
        self.plant, self.state = plant_from(self.settings)
        self.dt_ns = dt_nanoseconds(self.settings.dt)
        self.last_step = self.steps(self.settings)
        self.k = 0
        self.done = False             # t_final reached: forces are no longer applied
        self.force = (0.0, 0.0, 0.0)  # realtime: held until the first setpoint arrives
        self.change = None            # (settings, plant) checked by on_set_parameters
        self.finished = Future()
        self.odom_msg = Odometry()
        self.odom_pub = self.create_publisher(Odometry, 'odom', qos.CONTROL)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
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
        self.controllers = 0
        if self.settings.mode == 'lockstep':
            self.timer = self.create_timer(RESEND_PERIOD, self.on_resend, clock=wall)
        else:
            self.timer = self.create_timer(self.settings.dt, self.on_realtime_tick, clock=wall)
        self.started = self.settings.autostart
        self.start_srv = self.create_service(Trigger, '~/start', self.on_start)
        self.get_logger().info(
            f'{self.settings.mode} plant: m = {self.settings.mass} kg, '
            f'dt = {self.settings.dt} s, t_final = {self.settings.t_final} s'
            + ('' if self.started else '; waiting for ~/start'))
        if self.started:
            self.publish_sample()
        else:
            # Until ~/start, publish sample 0 as a heartbeat: the loop answers it (the force is
            # not applied), so whoever records the run can see every topic flow before it
            # starts, and misses nothing.
            self.heartbeat = self.create_timer(HEARTBEAT_PERIOD, self.publish_sample, clock=wall)

    def on_start(self, request, response):
        """~/start: begin the run (for ``autostart: false``)."""
        response.success = not self.started
        response.message = 'started' if not self.started else 'already running'
        if not self.started:
            self.started = True
            self.heartbeat.cancel()
            self.waiting_since = self.wall.now()
            self.publish_sample()
        return response

    # -- publishing -------------------------------------------------------------------------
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
            self.get_logger().error(f'step {self.k}: the vehicle left the envelope: {error}')
            self.finish(EXIT_FAILED)
            return
        self.k += 1
        self.waiting_since = self.wall.now()
        last = self.last_step is not None and self.k >= self.last_step
        self.publish_sample(last or self.k % self.settings.clock_decimation == 0)
        if last:
            self.get_logger().info(f'reached t_final = {self.settings.t_final} s '
                                   f'after {self.k} steps; holding the last state')
            self.timer.cancel()
            self.done = True

    def finish(self, code: int):
        if not self.finished.done():
            self.finished.set_result(code)

    # -- callbacks --------------------------------------------------------------------------
    def on_force(self, data: bytes):
        """Lockstep: a force stamped t_k advances the plant; others are ignored by stamp."""
        try:
            msg = wire.decode(data, wire.WRENCH_STAMPED)
            force = conversions.wrench_to_force(msg)
            k = sample_index(conversions.from_time(msg.header.stamp), self.dt_ns)
        except DftcError as error:
            self.get_logger().warn(f'ignored force setpoint: {error}',
                                   throttle_duration_sec=1.0)
            return
        if self.settings.mode == 'realtime':
            self.force = force
            self.last_force_time = self.wall.now()
            if self.stale:
                self.stale = False
                self.get_logger().info('force setpoints are back')
            return
        if k != self.k or self.done or not self.started:
            return  # a duplicate, late or early answer: not the one the plant waits for
        self.advance(force)

    def on_resend(self):
        """Lockstep: re-send odom_k while waiting; give up after force_timeout."""
        if self.done or not self.started:
            return
        controllers = self.force_sub.get_publisher_count()
        if controllers != self.controllers:  # a controller came (or went): count from now
            self.controllers = controllers
            self.waiting_since = self.wall.now()
        waited = (self.wall.now() - self.waiting_since).nanoseconds * 1e-9
        if waited > self.settings.force_timeout:
            self.get_logger().error(
                f'no force_setpoint for t = {sample_stamp(self.k, self.dt_ns) * 1e-9:.6f} s '
                f'(step {self.k}) within force_timeout = {self.settings.force_timeout} s; '
                'stopping')
            self.finish(EXIT_FAILED)
            return
        self.publish_sample()

    def on_realtime_tick(self):
        """Realtime: step with the last force held (zero-order hold), or stale_force."""
        if self.done or not self.started:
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
            if self.settings.stale_force == 'zero':
                force = (0.0, 0.0, 0.0)
        self.advance(force)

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
        """The step after which the run ends, or None for ``t_final`` 0 (until stopped)."""
        return steps_for(settings.t_final, settings.dt) if settings.t_final > 0 else None


def main(args=None):
    """Entry point of ``lgvi_plant``."""
    code = run_node(LGVIPlantNode, 'lgvi_plant', args)
    sys.exit(code if code != EXIT_OK else 0)


if __name__ == '__main__':
    main()
