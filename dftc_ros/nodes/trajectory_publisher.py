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
trajectory_publisher: the desired trajectory with its preview, on the simulation clock.

It publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory) whose points are b_d,
v_d, a_d at t_k, t_{k+1}, ..., t_{k+n-1} (n = ``preview_points``), driven by the /clock:
a new window starts at the current t_k whenever less than half of the last one lies ahead
(or less than the last gap between /clock ticks plus 3 points, for a plant that publishes
/clock only every few steps, ``clock_decimation``), so the controller always holds the
t_{k+1}, t_{k+2} points it needs before odom_k arrives, and the topic carries one message
per n/2 steps instead of one per step. A /clock tick that repeats (a lockstep plant
re-sending a sample because nobody answered) or goes back (a plant's ``~/reset``)
re-publishes the window, so a lost first window cannot stall the loop and a restarted run
finds its reference.

Which time indexes the reference: with ``use_sim_time`` true, the /clock (t = 0 of the
trajectory at the simulation's t = 0). With ``use_sim_time`` false (rclpy's default) a wall
timer at 1/Δt, the trajectory's t = 0 at start-up and its windows stamped on the node clock
from then (``header.stamp`` the window's start, ``time_from_start`` each point's offset), so a
controller on wall time (``sampling: timer``) reads them as they are; until a /clock is heard;
from then on the /clock, as with use_sim_time, so that the three nodes
started with no parameters at all fly: the plant stamps odometry with its simulation time
and publishes it on /clock, and the controller looks the reference up by that stamp. (The
node's own clock, and so ``use_sim_time``, stays as given.) ``~/start`` (std_srvs/Trigger)
starts the trajectory again from its t = 0, now. Changing a trajectory parameter at run time
switches the trajectory at once.

For the views (docs/views.md) it also publishes ``desired_path`` (nav_msgs/Path in the world
frame): ``path_points`` poses of the trajectory from its t = 0 to ``path_duration``, each
stamped with its time on the clock the windows use (t = 0 at the anchor), with transient
local durability, so RViz or Foxglove opened later still get it. It goes out once, and again
only when t = 0 moves (``~/start``, the first /clock, a reset of the simulation) or the
trajectory changes: never per sample.
"""

from __future__ import annotations

import sys

from dftc_ros.core.errors import DftcError
from dftc_ros.core.settings import TrajectorySettings
from dftc_ros.core.timing import dt_nanoseconds, sample_index, sample_stamp
from dftc_ros.core.trajectory import Blend, changed, trajectory_from
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import as_declared_types, changed_settings, declare_settings
from dftc_ros.ros.runner import run_node
from nav_msgs.msg import Path
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

CLOCK_PATIENCE = 5.0  # s, wall: on use_sim_time, how long to wait for /clock before a warning


class TrajectoryPublisherNode(Node):
    """Samples a core Trajectory on the Δt grid and publishes the preview window."""

    def __init__(self, startup=None):
        super().__init__('trajectory_publisher')
        self.settings = declare_settings(self, TrajectorySettings, startup)
        self.trajectory = trajectory_from(self.settings)
        self.dt_ns = dt_nanoseconds(self.settings.dt)
        self.change = None            # (settings, trajectory) checked by on_set_parameters
        self.last_k = None
        self.gap = 1                  # steps between the last two ticks
        self.window = None            # (first k, one past the last k) of the last window
        self.pub = self.create_publisher(MultiDOFJointTrajectory, 'reference', qos.CONTROL)
        self.path_pub = self.create_publisher(Path, 'desired_path', qos.PATH)
        self.add_pre_set_parameters_callback(self.on_pre_set_parameters)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.follows_clock = self.get_parameter('use_sim_time').value
        self.clock_sub = self.create_subscription(ClockMsg, '/clock', self.on_clock, qos.CLOCK)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.start = self.wall.now()
        # t = 0 of the trajectory: on wall time the node clock's time at start-up (so the
        # windows carry the node clock's stamps, as any consumer reads them); on /clock the
        # sample 0 of the simulation; ~/start moves it to now
        self.anchor_ns = self.get_clock().now().nanoseconds
        self.anchor_k = 0
        self.start_srv = self.create_service(Trigger, '~/start', self.on_start)
        self.timer = None
        if not self.follows_clock:
            self.timer = self.create_timer(self.settings.dt, self.on_timer, clock=self.wall)
        self.clock_check = self.create_timer(CLOCK_PATIENCE, self.on_clock_check,
                                             clock=self.wall)
        self.publish_path()
        self.get_logger().info(
            f'{self.settings.type} trajectory, {self.settings.preview_points} preview points, '
            + ('on /clock' if self.follows_clock else
               'on wall time since start-up until a /clock is heard, then on /clock'))

    def on_clock(self, msg: ClockMsg):
        try:
            k = sample_index(conversions.from_time(msg.clock), self.dt_ns)
        except DftcError as error:
            self.get_logger().warn(f'ignored /clock: {error}', throttle_duration_sec=1.0)
            return
        if not self.follows_clock:
            # use_sim_time false and a /clock appears: whoever stamps odometry runs it
            self.follows_clock = True
            self.destroy_timer(self.timer)
            self.timer = None
            self.last_k, self.gap, self.window = None, 1, None
            self.publish_path()
            self.get_logger().info(
                f'/clock heard (t = {k * self.settings.dt:g} s): the reference now follows it '
                'instead of wall time since start-up')
        self.tick(k)

    def on_start(self, request, response):
        """~/start: the trajectory starts again from its t = 0, now, on the node clock."""
        if self.follows_clock:
            self.anchor_k = self.last_k or 0
            now = f'sim time {sample_stamp(self.anchor_k, self.dt_ns) * 1e-9:.3f} s'
        else:
            self.start = self.wall.now()
            self.anchor_ns = self.get_clock().now().nanoseconds
            now = f'{self.anchor_ns * 1e-9:.3f} s'
        self.last_k, self.gap, self.window = None, 1, None
        self.publish_path()
        response.success, response.message = True, f'trajectory started at {now}'
        self.get_logger().info(response.message)
        if self.follows_clock:
            self.tick(self.anchor_k)
        return response

    def on_clock_check(self):
        """Once, CLOCK_PATIENCE s after start-up: say so if no /clock came on use_sim_time."""
        self.clock_check.cancel()
        if self.get_parameter('use_sim_time').value and self.last_k is None:
            self.get_logger().warn(
                f'no /clock within {CLOCK_PATIENCE:g} s: with use_sim_time true the reference '
                'goes out on /clock ticks only (lgvi_plant publishes it: is one running in this '
                'ROS_DOMAIN_ID, with the same /clock remapping?)')

    def on_timer(self):
        elapsed = (self.wall.now() - self.start).nanoseconds
        self.tick(elapsed // self.dt_ns)  # the sample due by now: wall time is off the grid

    def tick(self, k: int):
        """Publish a window from k if k repeats, goes back, or the last window is half used."""
        n = self.settings.preview_points
        if self.last_k is not None and k > self.last_k:
            self.gap = k - self.last_k
            if self.gap + 3 > n:
                self.get_logger().warn(
                    f'/clock ticks {self.gap} steps apart but a window holds only '
                    f'preview_points = {n}: the controller will wait for references; raise '
                    f'preview_points above {self.gap + 3}', throttle_duration_sec=10.0)
        went_back = self.last_k is not None and k < self.last_k
        if went_back and self.follows_clock:
            restarted = self.anchor_k != 0
            self.anchor_k = 0                  # the simulation restarted: so does its t = 0
            if restarted:
                self.publish_path()
        if (self.window is None or k == self.last_k or went_back or k < self.window[0]
                or self.window[1] - k < max(3, n // 2, self.gap + 3)):
            self.publish_from(k)
        self.last_k = k

    def publish_from(self, k: int):
        """Publish the window t_k ... t_{k+n-1}."""
        n = self.settings.preview_points
        if self.follows_clock:       # stamps: the simulation's t_k; b_d at t_k - t_start
            preview = self.trajectory.preview(k - self.anchor_k, self.settings.dt, n)
            stamp = sample_stamp(k, self.dt_ns)
        else:                        # stamps: the node clock's, from the start time
            preview = self.trajectory.preview(k, self.settings.dt, n)
            stamp = self.anchor_ns + sample_stamp(k, self.dt_ns)
        # the CDR bytes, built by dftc_ros.ros.wire at a third of rclpy's cost
        self.pub.publish(wire.preview_to_trajectory_cdr(
            preview, stamp, self.dt_ns, self.settings.world_frame))
        self.window = (k, k + n)

    def anchor_stamp(self) -> int:
        """Return the trajectory's t = 0 on the clock its windows are stamped on (ns)."""
        if self.follows_clock:
            return sample_stamp(self.anchor_k, self.dt_ns)
        return self.anchor_ns

    def publish_path(self):
        """desired_path: the trajectory from t = 0 to path_duration, stamped from the anchor."""
        duration, n = self.settings.path_duration, self.settings.path_points
        if duration <= 0.0:
            return
        times = np.linspace(0.0, duration, n)
        positions = [self.trajectory.sample(float(t)).position for t in times]
        start = self.anchor_stamp()
        self.path_pub.publish(conversions.path_cdr(
            start + np.round(times * 1e9).astype(np.int64), positions,
            self.settings.world_frame, start))

    def on_pre_set_parameters(self, params):
        return as_declared_types(TrajectorySettings.table, params)

    def on_set_parameters(self, params):
        """Check a change as a whole, building its trajectory once; refuse it with the reason."""
        result, self.change = changed_settings(self.settings, params, trajectory_from)
        return result

    def on_parameters_set(self, params):
        """Switch to the trajectory :meth:`on_set_parameters` checked, from the current k."""
        if self.change is None:
            return
        (self.settings, new), self.change = self.change, None
        if self.last_k is None:
            self.trajectory = new
        else:  # while running, from now: blended in (a setpoint moved is no jump), or at once
            now = (self.last_k - (self.anchor_k if self.follows_clock else 0)) * self.settings.dt
            self.trajectory = changed(self.trajectory, new, now, self.settings.max_acceleration,
                                      self.settings.max_jerk)
        blended = self.trajectory.duration if isinstance(self.trajectory, Blend) else 0.0
        self.get_logger().info(f'switched to a {self.settings.type} trajectory' + (
            f', blended over {blended:.2f} s' if blended else ''))
        if self.last_k is not None:
            self.publish_from(self.last_k)
        self.publish_path()


def main(args=None):
    """Entry point of ``trajectory_publisher``."""
    sys.exit(run_node(TrajectoryPublisherNode, 'trajectory_publisher', args))


if __name__ == '__main__':
    main()
