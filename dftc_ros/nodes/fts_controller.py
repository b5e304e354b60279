"""fts_controller: odom + reference in, force_setpoint out, with its stability certificate.

For each valid odometry sample (stamp t_k) it publishes one geometry_msgs/WrenchStamped
stamped t_k in the world frame, the certificate (std_msgs/Float64MultiArray labelled by
``conversions.CERTIFICATE_FIELDS``) and /diagnostics (on every change of level or message,
else once a second). All maths is in ``dftc_ros.core``; this node screens inputs, keeps the
preview, and reports.

Faults (docs/reliability.md): an invalid odometry or reference (non-finite, absurd, wrong
frame, off the Δt grid, a stamp that goes backwards or repeats with another state, a preview
too short) is rejected: no force is computed from it, ERROR goes to /diagnostics, and the
actuator keeps the last command. Odometry older than ``odom_timeout`` (node clock: sim time
under ``use_sim_time``) switches to the ``failsafe`` output, published every Δt, until valid
odometry returns; the watchdog looks every odom_timeout/10 (at most every Δt) while odometry
flows, so that at 1 kHz it does not cost a wake-up per sample. A lost sample is noticed:
𝒱_k - 𝒱_{k-1} is only formed from consecutive samples.
"""

from __future__ import annotations

import collections
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dftc_ros.core.errors import DftcError
from dftc_ros.core.factory import law_from
from dftc_ros.core.params import CONTROLLER
from dftc_ros.core.trajectory import Preview
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import check_changes, declare_node_parameters
from dftc_ros.ros.runner import run_node

#: 𝒱 may rise by this much from rounding alone: relative to 𝒱_k, or absolute (Table I's
#: discrete runs rise by at most 4e-26; issue 2's target for "machine precision" is 1e-20).
FLOAT_NOISE = 1e-9
FLOAT_NOISE_ABSOLUTE = 1e-20
DIAGNOSTICS_PERIOD = 1.0  # s, wall
MAX_PENDING = 50
LATENCY_WINDOW = 1000  # samples over which /diagnostics reports the latency quantiles
WATCHDOG_DIVISIONS = 10  # the stale-odometry check runs every odom_timeout / 10
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class FTSControllerNode(Node):
    """Thin adapter around DiscreteFTSLaw / SampledContinuousFTSLaw."""

    def __init__(self):
        super().__init__('fts_controller')
        self.settings = declare_node_parameters(self, CONTROLLER)
        self.law = law_from(self.settings)
        self.dt_ns = conversions.dt_nanoseconds(self.settings['dt'])
        self.references = {}          # k -> ReferencePoint, from the reference topic
        self.pending = {}             # k -> State waiting for its preview
        self.last_k = None            # last answered sample
        self.last_state = None
        self.last_lyapunov = None
        self.wrench = WrenchStamped()
        self.certificate = None
        self.gaps = 0
        self.rejected = 0
        self.latencies = collections.deque(maxlen=LATENCY_WINDOW)  # ns, odom in -> force out
        self.processing = collections.deque(maxlen=LATENCY_WINDOW)  # ns, answer() -> force out
        self.status = (OK, 'waiting for odometry')
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_valid_odom = None   # node-clock time of the last valid odometry
        self.in_failsafe = False
        self.last_diagnostics = None
        self.force_pub = self.create_publisher(WrenchStamped, 'force_setpoint', qos.CONTROL)
        self.certificate_pub = self.create_publisher(Float64MultiArray, 'certificate',
                                                     qos.CONTROL)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     qos.DIAGNOSTICS)
        # odom and reference are taken as CDR bytes and decoded by dftc_ros.ros.wire, at a
        # third to a quarter of rclpy's cost (bench/cdr_codec.py); the topic types are the same
        self.reference_sub = self.create_subscription(
            MultiDOFJointTrajectory, 'reference', self.on_reference, qos.CONTROL, raw=True)
        # No QoS deadline is requested: publishers that offer none (most odometry sources)
        # would not match. A lost publisher is seen through liveliness, stale data by the
        # odom_timeout watchdog below.
        self.odom_sub = self.create_subscription(
            Odometry, 'odom', self.on_odometry, qos.CONTROL, raw=True,
            event_callbacks=SubscriptionEventCallbacks(liveliness=self.on_liveliness))
        self.watchdog = self.create_timer(self.watch_period(), self.on_watchdog,
                                          clock=self.wall)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.get_logger().info(f"{self.settings['scheme']} FTS law, dt = {self.settings['dt']} s")

    # -- inputs -----------------------------------------------------------------------------
    def on_reference(self, data: bytes):
        """Store the preview points by grid index; serve odometry that waited for them."""
        try:
            msg = wire.decode(data, wire.TRAJECTORY)
            if msg.header.frame_id != self.settings['world_frame']:
                raise DftcError(f"frame_id {msg.header.frame_id!r} is not the world frame "
                                f"{self.settings['world_frame']!r}")
            if len(msg.points) < self.law.preview_points:
                raise DftcError(f'{len(msg.points)} points; the {self.settings["scheme"]} law '
                                f'needs {self.law.preview_points} (t_k ... t_k+'
                                f'{self.law.preview_points - 1})')
            points = conversions.trajectory_to_preview(msg, self.dt_ns,
                                                       self.settings['position_limit'])
        except DftcError as error:
            self.reject(f'rejected reference: {error}')
            return
        self.references.update(points)
        if self.last_k is not None:  # forget what lies behind the loop
            for k in [k for k in self.references if k < self.last_k - 2]:
                del self.references[k]
        for k in sorted(self.pending):
            if self.preview_for(k) is not None:
                self.answer(k, *self.pending.pop(k))

    def on_odometry(self, data: bytes, info: dict):
        """Screen odom_k; answer it with F_k, or keep it until the preview for k arrives."""
        # the middleware's reception (system clock, ns); an RMW that does not report it gives 0
        arrived = info.get('received_timestamp') or time.time_ns()
        try:
            msg = wire.decode(data, wire.ODOMETRY)
            k = conversions.stamp_index(conversions.from_time(msg.header.stamp), self.dt_ns)
            if msg.header.frame_id != self.settings['world_frame']:
                raise DftcError(f"frame_id {msg.header.frame_id!r} is not the world frame "
                                f"{self.settings['world_frame']!r}")
            state = conversions.odometry_to_state(msg, self.settings['position_limit'],
                                                  self.settings['speed_limit'])
        except DftcError as error:
            self.reject(f'rejected odometry: {error}')
            return
        if self.last_k is not None and k <= self.last_k:
            if k == self.last_k and state == self.last_state and self.certificate is not None:
                # a re-sent sample (the lockstep plant does this): repeat the same answer
                self.last_valid_odom = self.get_clock().now()
                self.force_pub.publish(self.wrench)
                self.certificate_pub.publish(self.certificate)
                return
            what = 'repeats with another state' if k == self.last_k else 'went backwards'
            self.reject(f'rejected odometry: stamp {k * self.dt_ns * 1e-9:.6f} s {what} '
                        f'(last {self.last_k * self.dt_ns * 1e-9:.6f} s)')
            return
        self.last_valid_odom = self.get_clock().now()
        if self.preview_for(k) is None:
            self.pending[k] = (state, arrived)
            while len(self.pending) > MAX_PENDING:
                del self.pending[min(self.pending)]
            return
        self.answer(k, state, arrived)

    def on_liveliness(self, event):
        if event.alive_count == 0 and self.last_valid_odom is not None:
            self.report(ERROR, 'odometry publisher lost (liveliness)')

    def preview_for(self, k: int):
        points = []
        for j in range(k, k + self.law.preview_points):
            point = self.references.get(j)
            if point is None:
                return None
            points.append(point)
        return Preview(tuple(points), self.settings['dt'])

    # -- the law ----------------------------------------------------------------------------
    def answer(self, k: int, state, arrived: int):
        """Compute and publish F_k and the certificate; report.

        ``arrived`` is the time (system clock, ns) at which the middleware received odom_k:
        the time to the force's publication, so with rclpy's wake-up, take and decode and any
        wait behind other callbacks, is reported as ``latency_p50_us``/``latency_p99_us`` on
        /diagnostics; the time from this call to the publication, the node's own work, as
        ``processing_p50_us``/``processing_p99_us``.
        """
        started = time.time_ns()
        try:
            command = self.law.force(state, self.preview_for(k))
        except DftcError as error:
            self.reject(f'no force for t_k = {k * self.dt_ns * 1e-9:.6f} s: {error}')
            return
        ns = k * self.dt_ns
        self.force_pub.publish(conversions.force_to_wrench(
            command.force, ns, self.settings['world_frame'], self.wrench))
        published = time.time_ns()
        self.latencies.append(published - arrived)
        self.processing.append(published - started)
        lyapunov = command.certificate.lyapunov
        consecutive = self.last_k is not None and k == self.last_k + 1
        gap = self.last_k is not None and k > self.last_k + 1
        self.gaps += gap
        delta = lyapunov - self.last_lyapunov if consecutive and self.last_lyapunov is not None \
            else 0.0
        self.certificate = conversions.certificate_message(command, ns, delta)
        self.certificate_pub.publish(self.certificate)
        recovered = self.status[0] == ERROR or self.in_failsafe
        self.last_k, self.last_state, self.last_lyapunov = k, state, lyapunov
        if self.in_failsafe:
            self.in_failsafe = False
            self.watchdog.timer_period_ns = round(self.watch_period() * 1e9)
        values = {'t': ns * 1e-9, 'V': lyapunov, 'gaps': self.gaps, 'rejected': self.rejected}
        if command.certificate.saturated:
            self.report(WARN, 'force clipped at max_thrust or max_tilt: the FTS certificate '
                              'does not hold while clipped, so a rise of V is expected', values)
        elif gap and not recovered:
            self.report(WARN, f'sample gap before t = {ns * 1e-9:.6f} s: the law restarts '
                              'from this sample', values)
        elif delta > max(FLOAT_NOISE * lyapunov, FLOAT_NOISE_ABSOLUTE):
            self.report(WARN, f'Lyapunov value increased by {delta:.3e} at t = '
                              f'{ns * 1e-9:.6f} s', values)
        else:
            self.report(OK, 'recovered: tracking' if recovered else 'tracking', values)

    def on_watchdog(self):
        """Stale odometry: publish the failsafe output every Δt until odometry returns.

        Age is measured on the node's clock: with ``use_sim_time`` a paused simulation (a
        lockstep plant waiting for its force) is not stale, and a failsafe force can never
        be taken for the answer to the sample the plant waits for.
        """
        if self.last_valid_odom is None:
            return
        now = self.get_clock().now()
        age = (now - self.last_valid_odom).nanoseconds * 1e-9
        if age <= self.settings['odom_timeout']:
            return
        if not self.in_failsafe:
            self.in_failsafe = True
            self.watchdog.timer_period_ns = round(self.settings['dt'] * 1e9)
        self.last_lyapunov = None  # the recursion restarts from the next valid sample
        force = (self.law.model.hover_force if self.settings['failsafe'] == 'hold'
                 else (0.0, 0.0, 0.0))
        stamp = now.nanoseconds
        self.force_pub.publish(conversions.force_to_wrench(
            force, stamp, self.settings['world_frame'], WrenchStamped()))
        self.report(ERROR, f'stale odometry: none valid for {age:.2f} s '
                           f"(odom_timeout {self.settings['odom_timeout']} s); failsafe "
                           f"{self.settings['failsafe']}")

    def watch_period(self) -> float:
        """Period of the stale-odometry check while odometry flows, s (wall)."""
        return max(self.settings['dt'], self.settings['odom_timeout'] / WATCHDOG_DIVISIONS)

    # -- parameters and diagnostics ---------------------------------------------------------
    def on_set_parameters(self, params):
        result, values = check_changes(CONTROLLER, self.settings, params, law_from)
        if values is not None:
            self.settings = values
            self.law = law_from(values)
            self.watchdog.timer_period_ns = round(
                (values['dt'] if self.in_failsafe else self.watch_period()) * 1e9)
            self.get_logger().info('parameters changed: ' + ', '.join(
                f'{p.name} = {p.value}' for p in params))
        return result

    def reject(self, reason: str):
        self.rejected += 1
        self.report(ERROR, reason, {'rejected': self.rejected})

    def report(self, level, message: str, values: dict | None = None):
        """Publish /diagnostics on a change of level or message, or once a period."""
        now = self.wall.now()
        changed = (level, message) != self.status
        due = (self.last_diagnostics is None
               or (now - self.last_diagnostics).nanoseconds * 1e-9 >= DIAGNOSTICS_PERIOD)
        if level == ERROR and (level, message) != self.status:
            self.get_logger().error(message, throttle_duration_sec=1.0)
        self.status = (level, message)
        if not (changed or due):
            return
        self.last_diagnostics = now
        status = DiagnosticStatus(level=level, name=f'{self.get_fully_qualified_name()}: FTS law',
                                  message=message, hardware_id=self.get_namespace())
        values = dict(values or {})
        for name, samples in (('latency', self.latencies), ('processing', self.processing)):
            if samples:
                ordered = sorted(samples)
                values[f'{name}_p50_us'] = round(ordered[len(ordered) // 2] * 1e-3, 1)
                values[f'{name}_p99_us'] = round(
                    ordered[int(0.99 * (len(ordered) - 1))] * 1e-3, 1)
        status.values = [KeyValue(key=k, value=repr(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_pub.publish(array)


def main(args=None):
    """Entry point of ``fts_controller``."""
    sys.exit(run_node(FTSControllerNode, 'fts_controller', args))


if __name__ == '__main__':
    main()
