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

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from dftc_ros.core.errors import DftcError
from dftc_ros.core.laws import law_from
from dftc_ros.core.monitor import ERROR, OK, CertificateMonitor, Quantiles
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.core.timing import dt_nanoseconds, sample_index, sample_stamp
from dftc_ros.core.trajectory import PreviewBuffer
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import as_declared_types, changed_settings, declare_settings
from dftc_ros.ros.runner import run_node

DIAGNOSTICS_PERIOD = 1.0  # s, wall
MAX_PENDING = 50  # odometry samples held while their preview has not arrived
LATENCY_WINDOW = 1000  # samples over which /diagnostics reports the latency quantiles
WATCHDOG_DIVISIONS = 10  # the stale-odometry check runs every odom_timeout / 10


class FTSControllerNode(Node):
    """Thin adapter around the law that ``core.laws.law_from`` picks."""

    def __init__(self, startup=None):
        super().__init__('fts_controller')
        self.settings = declare_settings(self, ControllerSettings, startup)
        self.law = law_from(self.settings)
        self.dt_ns = dt_nanoseconds(self.settings.dt)
        self.preview = PreviewBuffer()  # k -> ReferencePoint, from the reference topic
        self.pending = {}             # k -> (State, arrival ns) waiting for its preview
        self.monitor = CertificateMonitor()  # 𝒱 between answered samples; last answered k
        self.last_state = None
        self.wrench = WrenchStamped()
        self.certificate = None
        self.rejected = 0
        self.latency = Quantiles(LATENCY_WINDOW)     # ns, odom received -> force out
        self.processing = Quantiles(LATENCY_WINDOW)  # ns, answer() -> force out
        self.status = (OK, 'waiting for odometry')
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_valid_odom = None   # node-clock time of the last valid odometry
        self.in_failsafe = False
        self.last_diagnostics = None
        self.change = None            # (settings, law) checked by on_set_parameters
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
        self.add_pre_set_parameters_callback(self.on_pre_set_parameters)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.get_logger().info(f'{self.settings.scheme} FTS law, dt = {self.settings.dt} s')

    # -- inputs -----------------------------------------------------------------------------
    def on_reference(self, data: bytes):
        """Store the preview points by grid index; serve odometry that waited for them."""
        try:
            msg = wire.decode(data, wire.TRAJECTORY)
            self.check_frame(msg.header.frame_id)
            if len(msg.points) < self.law.preview_points:
                raise DftcError(f'{len(msg.points)} points; the {self.settings.scheme} law '
                                f'needs {self.law.preview_points} (t_k ... t_k+'
                                f'{self.law.preview_points - 1})')
            points = conversions.trajectory_to_preview(msg, self.dt_ns,
                                                       self.settings.position_limit)
        except DftcError as error:
            self.reject(f'rejected reference: {error}')
            return
        self.preview.add(points)
        if self.monitor.last_k is not None:  # forget what lies behind the loop
            self.preview.forget_before(self.monitor.last_k - 2)
        for k in sorted(self.pending):
            preview = self.preview.window(k, self.law.preview_points)
            if preview is not None:
                state, arrived = self.pending.pop(k)
                self.answer(k, state, arrived, preview)

    def on_odometry(self, data: bytes, info: dict):
        """Screen odom_k; answer it with F_k, or keep it until the preview for k arrives."""
        # the middleware's reception (system clock, ns); an RMW that does not report it gives 0
        arrived = info.get('received_timestamp') or time.time_ns()
        try:
            msg = wire.decode(data, wire.ODOMETRY)
            k = sample_index(conversions.from_time(msg.header.stamp), self.dt_ns)
            self.check_frame(msg.header.frame_id)
            state = conversions.odometry_to_state(msg, self.settings.position_limit,
                                                  self.settings.speed_limit)
        except DftcError as error:
            self.reject(f'rejected odometry: {error}')
            return
        last_k = self.monitor.last_k
        if last_k is not None and k <= last_k:
            if k == last_k and state == self.last_state and self.certificate is not None:
                # a re-sent sample (the lockstep plant does this): repeat the same answer
                self.last_valid_odom = self.get_clock().now()
                self.force_pub.publish(self.wrench)
                self.certificate_pub.publish(self.certificate)
                return
            what = 'repeats with another state' if k == last_k else 'went backwards'
            self.reject(f'rejected odometry: stamp {self.seconds(k):.6f} s {what} '
                        f'(last {self.seconds(last_k):.6f} s)')
            return
        self.last_valid_odom = self.get_clock().now()
        preview = self.preview.window(k, self.law.preview_points)
        if preview is None:
            self.pending[k] = (state, arrived)
            while len(self.pending) > MAX_PENDING:
                del self.pending[min(self.pending)]
            return
        self.answer(k, state, arrived, preview)

    def on_liveliness(self, event):
        if event.alive_count == 0 and self.last_valid_odom is not None:
            self.report(ERROR, 'odometry publisher lost (liveliness)')

    def check_frame(self, frame_id: str):
        if frame_id != self.settings.world_frame:
            raise DftcError(f'frame_id {frame_id!r} is not the world frame '
                            f'{self.settings.world_frame!r}')

    def seconds(self, k: int) -> float:
        """t_k, s, for messages."""
        return sample_stamp(k, self.dt_ns) * 1e-9

    # -- the law ----------------------------------------------------------------------------
    def answer(self, k: int, state, arrived: int, preview):
        """Compute and publish F_k and the certificate; report.

        ``arrived`` is the time (system clock, ns) at which the middleware received odom_k:
        the time to the force's publication, so with rclpy's wake-up, take and decode and any
        wait behind other callbacks, is reported as ``latency_p50_us``/``latency_p99_us`` on
        /diagnostics; the time from this call to the publication, the node's own work, as
        ``processing_p50_us``/``processing_p99_us``.
        """
        started = time.time_ns()
        try:
            out = self.law.force(state.position, state.velocity, preview)
        except DftcError as error:
            self.reject(f'no force for t_k = {self.seconds(k):.6f} s: {error}')
            return
        ns = sample_stamp(k, self.dt_ns)
        self.force_pub.publish(conversions.force_to_wrench(
            out.force, ns, self.settings.world_frame, self.wrench))
        published = time.time_ns()
        self.latency.add(published - arrived)
        self.processing.add(published - started)
        recovering = self.status[0] == ERROR or self.in_failsafe
        verdict = self.monitor.judge(k, float(out.lyapunov), bool(out.saturated), ns * 1e-9,
                                     recovering)
        self.certificate = conversions.certificate_message(out, ns, verdict.rise)
        self.certificate_pub.publish(self.certificate)
        self.last_state = state
        if self.in_failsafe:
            self.in_failsafe = False
            self.watchdog.timer_period_ns = round(self.watch_period() * 1e9)
        self.report(verdict.level, verdict.message,
                    {'t': ns * 1e-9, 'V': float(out.lyapunov), 'gaps': self.monitor.gaps,
                     'rejected': self.rejected})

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
        if age <= self.settings.odom_timeout:
            return
        if not self.in_failsafe:
            self.in_failsafe = True
            self.watchdog.timer_period_ns = self.dt_ns
        self.monitor.restart()  # the recursion restarts from the next valid sample
        hold = self.settings.failsafe == 'hold'
        force = self.law.model.hover_force if hold else (0.0, 0.0, 0.0)
        self.force_pub.publish(conversions.force_to_wrench(
            force, now.nanoseconds, self.settings.world_frame, WrenchStamped()))
        self.report(ERROR, f'stale odometry: none valid for {age:.2f} s '
                           f'(odom_timeout {self.settings.odom_timeout} s); failsafe '
                           f'{self.settings.failsafe}')

    def watch_period(self) -> float:
        """Period of the stale-odometry check while odometry flows, s (wall)."""
        return max(self.settings.dt, self.settings.odom_timeout / WATCHDOG_DIVISIONS)

    # -- parameters and diagnostics ---------------------------------------------------------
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
        (self.settings, self.law), self.change = self.change, None
        self.watchdog.timer_period_ns = (self.dt_ns if self.in_failsafe
                                         else round(self.watch_period() * 1e9))
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name} = {p.value}' for p in params))

    def reject(self, reason: str):
        self.rejected += 1
        self.report(ERROR, reason, {'rejected': self.rejected})

    def report(self, level: int, message: str, values: dict | None = None):
        """Publish /diagnostics on a change of level or message, or once a period."""
        now = self.wall.now()
        changed = (level, message) != self.status
        due = (self.last_diagnostics is None
               or (now - self.last_diagnostics).nanoseconds * 1e-9 >= DIAGNOSTICS_PERIOD)
        if level == ERROR and changed:
            self.get_logger().error(message, throttle_duration_sec=1.0)
        self.status = (level, message)
        if not (changed or due):
            return
        self.last_diagnostics = now
        values = {**(values or {}), **self.latency.report('latency'),
                  **self.processing.report('processing')}
        self.diagnostics_pub.publish(conversions.diagnostics(
            f'{self.get_fully_qualified_name()}: FTS law', level, message, self.get_namespace(),
            values, self.get_clock().now().to_msg()))


def main(args=None):
    """Entry point of ``fts_controller``."""
    sys.exit(run_node(FTSControllerNode, 'fts_controller', args))


if __name__ == '__main__':
    main()
