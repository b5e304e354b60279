"""fts_controller: odom + reference in, force_setpoint out, with its stability certificate.

For each odometry sample (stamp t_k) it publishes one geometry_msgs/WrenchStamped stamped
t_k in the world frame, the certificate (std_msgs/Float64MultiArray labelled by
``conversions.CERTIFICATE_FIELDS``) and, at most once a second or when the level changes,
/diagnostics. All maths is in ``dftc_ros.core``.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dftc_ros.core.errors import DftcError, InvalidParameterError
from dftc_ros.core.factory import law_from
from dftc_ros.core.params import CONTROLLER
from dftc_ros.core.trajectory import Preview
from dftc_ros.ros import conversions, qos
from dftc_ros.ros.parameters import check_changes, declare_table, undeclared_overrides
from dftc_ros.ros.runner import run_node

#: 𝒱 may rise by this much (relative to 𝒱_k, plus an absolute floor) from rounding alone.
FLOAT_NOISE = 1e-9
DIAGNOSTICS_PERIOD = 1.0  # s, wall
MAX_PENDING = 50


class FTSControllerNode(Node):
    """Thin adapter around DiscreteFTSLaw / SampledContinuousFTSLaw."""

    def __init__(self):
        super().__init__('fts_controller')
        unknown = undeclared_overrides(self, CONTROLLER)
        if unknown:
            raise InvalidParameterError(f'unknown parameter {unknown[0]!r} for fts_controller')
        self.settings = declare_table(self, CONTROLLER)
        self.law = law_from(self.settings)
        self.dt_ns = conversions.dt_nanoseconds(self.settings['dt'])
        self.references = {}          # k -> ReferencePoint, from the reference topic
        self.pending = {}             # k -> Odometry waiting for its preview
        self.last_k = None
        self.last_lyapunov = None
        self.last_force = None
        self.wrench = WrenchStamped()
        self.status = (DiagnosticStatus.OK, 'waiting for odometry')
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_diagnostics = None
        self.force_pub = self.create_publisher(WrenchStamped, 'force_setpoint', qos.CONTROL)
        self.certificate_pub = self.create_publisher(Float64MultiArray, 'certificate',
                                                     qos.CONTROL)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     qos.DIAGNOSTICS)
        self.reference_sub = self.create_subscription(
            MultiDOFJointTrajectory, 'reference', self.on_reference, qos.CONTROL)
        self.odom_sub = self.create_subscription(Odometry, 'odom', self.on_odometry,
                                                 qos.CONTROL)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.get_logger().info(f"{self.settings['scheme']} FTS law, dt = {self.settings['dt']} s")

    # -- inputs -----------------------------------------------------------------------------
    def on_reference(self, msg: MultiDOFJointTrajectory):
        """Store the preview points by grid index; serve odometry that waited for them."""
        try:
            points = conversions.trajectory_to_preview(msg, self.dt_ns)
        except DftcError as error:
            self.report(DiagnosticStatus.ERROR, f'rejected reference: {error}')
            return
        self.references.update(points)
        if self.last_k is not None:  # forget what lies behind the loop
            for k in [k for k in self.references if k < self.last_k - 2]:
                del self.references[k]
        for k in sorted(self.pending):
            if self.preview_for(k) is not None:
                self.answer(k, self.pending.pop(k))

    def on_odometry(self, msg: Odometry):
        """Answer odom_k with F_k, or keep it until the preview for k arrives."""
        try:
            k = conversions.stamp_index(conversions.from_time(msg.header.stamp), self.dt_ns)
        except DftcError as error:
            self.report(DiagnosticStatus.ERROR, f'rejected odometry: {error}')
            return
        if k == self.last_k and self.last_force is not None:
            # a re-sent sample: repeat the same answer, computed once
            self.force_pub.publish(self.wrench)
            self.certificate_pub.publish(self.certificate)
            return
        if self.preview_for(k) is None:
            self.pending[k] = msg
            while len(self.pending) > MAX_PENDING:
                del self.pending[min(self.pending)]
            return
        self.answer(k, msg)

    def preview_for(self, k: int):
        points = []
        for j in range(k, k + self.law.preview_points):
            point = self.references.get(j)
            if point is None:
                return None
            points.append(point)
        return Preview(tuple(points), self.settings['dt'])

    # -- the law ----------------------------------------------------------------------------
    def answer(self, k: int, msg: Odometry):
        """Compute and publish F_k, the certificate and (throttled) diagnostics."""
        if msg.header.frame_id != self.settings['world_frame']:
            self.report(DiagnosticStatus.ERROR,
                        f"odometry frame_id {msg.header.frame_id!r} is not the world frame "
                        f"{self.settings['world_frame']!r}")
            return
        try:
            state = conversions.odometry_to_state(msg)
            command = self.law.force(state, self.preview_for(k))
        except DftcError as error:
            self.report(DiagnosticStatus.ERROR, f'no force for t_k = {k * self.dt_ns * 1e-9}: '
                                                f'{error}')
            return
        ns = k * self.dt_ns
        self.force_pub.publish(conversions.force_to_wrench(
            command.force, ns, self.settings['world_frame'], self.wrench))
        lyapunov = command.certificate.lyapunov
        consecutive = self.last_k is not None and k == self.last_k + 1
        delta = lyapunov - self.last_lyapunov if consecutive else 0.0
        self.certificate = conversions.certificate_message(command, ns, delta)
        self.certificate_pub.publish(self.certificate)
        self.last_k, self.last_lyapunov, self.last_force = k, lyapunov, command.force
        if command.certificate.saturated:
            self.report(DiagnosticStatus.WARN, 'force clipped at max_thrust: the FTS '
                                               'certificate does not hold while clipped')
        elif delta > FLOAT_NOISE * max(lyapunov, 1e-12):
            self.report(DiagnosticStatus.WARN, f'Lyapunov value increased by {delta:.3e} '
                                               f'at t = {ns * 1e-9:.6f} s')
        else:
            self.report(DiagnosticStatus.OK, 'tracking', {'V': lyapunov, 'k': k})

    # -- parameters and diagnostics ---------------------------------------------------------
    def on_set_parameters(self, params):
        result, values = check_changes(CONTROLLER, self.settings, params, law_from)
        if values is not None:
            self.settings = values
            self.law = law_from(values)
            self.get_logger().info('gains changed: ' + ', '.join(
                f'{p.name} = {p.value}' for p in params))
        return result

    def report(self, level, message: str, values: dict | None = None):
        """Publish /diagnostics when the level changes, or once a DIAGNOSTICS_PERIOD."""
        now = self.wall.now()
        changed = level != self.status[0]
        due = (self.last_diagnostics is None
               or (now - self.last_diagnostics).nanoseconds * 1e-9 >= DIAGNOSTICS_PERIOD)
        self.status = (level, message)
        if level == DiagnosticStatus.ERROR:
            self.get_logger().error(message, throttle_duration_sec=1.0)
        if not (changed or due):
            return
        self.last_diagnostics = now
        status = DiagnosticStatus(level=level, name=f'{self.get_fully_qualified_name()}: FTS law',
                                  message=message, hardware_id=self.get_namespace())
        status.values = [KeyValue(key=k, value=repr(v)) for k, v in (values or {}).items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)


def main(args=None):
    """Entry point of ``fts_controller``."""
    sys.exit(run_node(FTSControllerNode, 'fts_controller', args))


if __name__ == '__main__':
    main()
