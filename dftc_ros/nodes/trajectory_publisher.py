"""trajectory_publisher: the desired trajectory with its preview, on the simulation clock.

It publishes ``reference`` (trajectory_msgs/MultiDOFJointTrajectory) whose points are b_d,
v_d, a_d at t_k, t_{k+1}, ..., t_{k+n-1} (n = ``preview_points``), driven by the /clock:
a new window starts at the current t_k whenever less than half of the last one lies ahead
(or less than the last gap between /clock ticks plus 3 points, for a plant that publishes
/clock only every few steps, ``clock_decimation``), so the controller always holds the
t_{k+1}, t_{k+2} points it needs before odom_k arrives, and the topic carries one message
per n/2 steps instead of one per step. A /clock tick
that repeats (a lockstep plant re-sending a sample because nobody answered) re-publishes
the window, so a lost first window cannot stall the loop. Without a /clock
(``use_sim_time`` false) a wall timer at 1/Δt drives it, with t = 0 at start-up. Changing a
trajectory parameter at run time switches the trajectory at once.
"""

from __future__ import annotations

import sys

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dftc_ros.core.errors import DftcError
from dftc_ros.core.factory import trajectory_from
from dftc_ros.core.params import TRAJECTORY
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import check_changes, declare_node_parameters
from dftc_ros.ros.runner import run_node


class TrajectoryPublisherNode(Node):
    """Samples a core Trajectory on the Δt grid and publishes the preview window."""

    def __init__(self):
        super().__init__('trajectory_publisher')
        self.settings = declare_node_parameters(self, TRAJECTORY)
        self.trajectory = trajectory_from(self.settings)
        self.dt_ns = conversions.dt_nanoseconds(self.settings['dt'])
        self.last_k = None
        self.gap = 1                  # steps between the last two ticks
        self.window = None            # (first k, one past the last k) of the last window
        self.pub = self.create_publisher(MultiDOFJointTrajectory, 'reference', qos.CONTROL)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        if self.get_parameter('use_sim_time').value:
            self.clock_sub = self.create_subscription(ClockMsg, '/clock', self.on_clock,
                                                      qos.CLOCK)
        else:
            wall = Clock(clock_type=ClockType.STEADY_TIME)
            self.start = wall.now()
            self.wall = wall
            self.timer = self.create_timer(self.settings['dt'], self.on_timer, clock=wall)
        self.get_logger().info(f"{self.settings['type']} trajectory, "
                               f"{self.settings['preview_points']} preview points")

    def on_clock(self, msg: ClockMsg):
        try:
            k = conversions.stamp_index(conversions.from_time(msg.clock), self.dt_ns)
        except DftcError as error:
            self.get_logger().warn(f'ignored /clock: {error}', throttle_duration_sec=1.0)
            return
        self.tick(k)

    def on_timer(self):
        elapsed = (self.wall.now() - self.start).nanoseconds
        self.tick(elapsed // self.dt_ns)

    def tick(self, k: int):
        """Publish a window from k if k repeats or the last window is half used up."""
        n = self.settings['preview_points']
        if self.last_k is not None and k > self.last_k:
            self.gap = k - self.last_k
            if self.gap + 3 > n:
                self.get_logger().warn(
                    f'/clock ticks {self.gap} steps apart but a window holds only '
                    f'preview_points = {n}: the controller will wait for references; raise '
                    f'preview_points above {self.gap + 3}', throttle_duration_sec=10.0)
        if (self.window is None or k == self.last_k or k < self.window[0]
                or self.window[1] - k < max(3, n // 2, self.gap + 3)):
            self.publish_from(k)
        self.last_k = k

    def publish_from(self, k: int):
        """Publish the window t_k ... t_{k+n-1}."""
        preview = self.trajectory.preview(k, self.settings['dt'], self.settings['preview_points'])
        # the CDR bytes, built by dftc_ros.ros.wire at a third of rclpy's cost
        self.pub.publish(wire.preview_to_trajectory_cdr(
            preview.points, k * self.dt_ns, self.dt_ns, self.settings['world_frame']))
        self.window = (k, k + self.settings['preview_points'])

    def on_set_parameters(self, params):
        result, values = check_changes(TRAJECTORY, self.settings, params, trajectory_from)
        if values is not None:
            self.settings = values
            self.trajectory = trajectory_from(values)
            self.get_logger().info(f"switched to a {values['type']} trajectory")
            if self.last_k is not None:
                self.publish_from(self.last_k)
        return result


def main(args=None):
    """Entry point of ``trajectory_publisher``."""
    sys.exit(run_node(TrajectoryPublisherNode, 'trajectory_publisher', args))


if __name__ == '__main__':
    main()
