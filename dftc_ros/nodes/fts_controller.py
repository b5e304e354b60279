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
fts_controller: odom + reference in, force_setpoint out, with its stability certificate.

For each valid odometry sample (stamp t_k) it publishes one geometry_msgs/WrenchStamped
stamped t_k in the world frame, the certificate (std_msgs/Float64MultiArray labelled by
``conversions.CERTIFICATE_FIELDS``), the same by name on ``certificate_fields``
(diagnostic_msgs/DiagnosticArray, ``conversions.CERTIFICATE_KEYS``: what Foxglove and
PlotJuggler plot by name, docs/views.md) and /diagnostics (at once when the level rises above
the one last published, any other change at most every 0.1 s, and once a second). All maths is in
``dftc_ros.core``; this node screens inputs, keeps the preview, and reports. ``flown_path``
(nav_msgs/Path of the positions it answered) goes out on a wall timer every
``flown_path_period``, one pose per message, never from the sample path.

Faults (docs/reliability.md):

- An invalid odometry or reference (non-finite, absurd, wrong frame, off the Δt grid, a
  reference whose times do not increase, a preview too short) is rejected: no force is
  computed from it, ERROR goes to /diagnostics, the actuator keeps the last command.
- Time that jumps (``core.timing.Timeline``): a sample far behind or ahead of the stream is
  refused; if the next one continues it, the stream has moved (a simulator reset, a clock
  jump) and the recursion restarts there, reported WARN. One outlier never poisons it.
- Odometry older than ``odom_timeout`` on the node clock (sim time under ``use_sim_time``)
  **or** on the steady clock (so a clock that does not move, as with ``use_sim_time`` and no
  /clock, cannot hide a lost stream), or odometry that waited longer than
  ``reference_timeout`` (steady) for its reference points, switches to the ``failsafe``
  output, published every Δt, with ERROR and the reason, until both are back. A paused
  lockstep simulation is not stale: the plant re-sends the sample it waits on every 0.25 s,
  so its stream stays alive; a stream that stops is. The watchdog needs two looks in a row
  (odom_timeout/10 apart) before it acts, so a machine that stalls for a moment does not
  trip it before the odometry queued meanwhile is read.
- A tracking error beyond ``max_position_error`` is ERROR; a reference that demands more
  thrust than the limit (m‖a_d − g‖) is WARN; answers later than Δt after reception are
  counted (``late``) and WARN when more than 5 % of the last 100 are.
- A lost sample is noticed: 𝒱_k - 𝒱_{k-1} is only formed from consecutive samples.
"""

from __future__ import annotations

import collections
import math
import sys
import time

from dftc_ros.core.errors import DftcError, PreviewError
from dftc_ros.core.laws import feedforward_thrust, law_from
from dftc_ros.core.model import norm, State
from dftc_ros.core.monitor import CertificateMonitor, ERROR, OK, Quantiles, WARN
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.core.timing import (
    dt_nanoseconds,
    sample_index,
    sample_stamp,
    SampleClock,
    Timeline,
)
from dftc_ros.core.trajectory import ReferenceTrack
from dftc_ros.ros import conversions, qos, wire
from dftc_ros.ros.parameters import as_declared_types, changed_settings, declare_settings
from dftc_ros.ros.runner import run_node
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import qos_policy_name_from_kind
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

DIAGNOSTICS_PERIOD = 1.0  # s, wall: /diagnostics at least this often
DIAGNOSTICS_MIN_PERIOD = 0.1  # s, wall: a change of message at the same level, at most this often
MAX_PENDING = 50  # odometry samples held while their preview has not arrived
MAX_JUMP = 10.0  # s, or 10 odom_timeout if longer: a stamp farther from the stream is a jump
LATE_WINDOW = 100  # answers over which the share of late ones is judged
LATE_SHARE = 0.05  # WARN when more of the last LATE_WINDOW answers came later than Δt
LATENCY_WINDOW = 1000  # samples over which /diagnostics reports the latency quantiles
WATCHDOG_DIVISIONS = 10  # the stale-odometry check runs every odom_timeout / 10


class FTSControllerNode(Node):
    """Thin adapter around the law that ``core.laws.law_from`` picks."""

    def __init__(self, startup=None):
        super().__init__('fts_controller')
        self.settings = declare_settings(self, ControllerSettings, startup)
        self.law = law_from(self.settings)
        self.dt_ns = dt_nanoseconds(self.settings.dt)
        self.track = ReferenceTrack()  # the reference points received, by time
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
        self.last_valid_odom = None   # (node clock, steady clock) of the last valid odometry
        self.waiting_since = None     # steady time since which a sample waits for its preview
        #                               (pending, or the tick of timer sampling)
        self.timeline = Timeline(self.max_jump())
        # timer sampling: the controller's own t_k, the latest odometry, the force in effect
        self.timer_mode = self.settings.sampling == 'timer'
        self.clock = SampleClock(self.dt_ns, self.max_jump())
        self.latest = None            # (stamp ns, State) of the newest valid odometry
        self.latest_clock = 0         # the node clock (ns) when it was taken
        self.force_in_effect = np.zeros(3)
        self.reused_ticks = 0         # ticks that found no odometry newer than the last tick
        self.used_stamp = None
        self.prediction_error = 0.0
        self.last_tick = self.wall.now()  # steady time of the last tick (or of the start)
        self.waiting_for = None       # t (ns) of the sample that waits for its reference
        self.in_failsafe = False
        self.odometry_refused = None  # the last odometry refused since the last valid one
        self.suspect = False          # the watchdog saw a fault once; it acts on the second
        self.late = collections.deque(maxlen=LATE_WINDOW)  # answered later than Δt?
        self.demanding = None         # (last k, message) of a reference beyond the limits
        self.last_diagnostics = None
        self.published = None         # (level, message) last on /diagnostics
        self.status_values = {}
        self.answered_ns = None       # t_k of the last answer, ns (odometry's or the tick's)
        self.waiting_tick = None      # timer sampling: (k, t_k) of a tick not answered yet
        self.latest_moved = None      # steady time the newest odometry's stamp last moved on
        self.change = None            # (settings, law) checked by on_set_parameters
        self.force_pub = self.create_publisher(WrenchStamped, 'force_setpoint', qos.CONTROL)
        # the same command as the kinematic acceleration a = F/m + g, as autopilots take it
        self.accel_pub = self.create_publisher(Vector3Stamped, 'accel_setpoint', qos.CONTROL)
        self.accel = Vector3Stamped()
        self.certificate_pub = self.create_publisher(Float64MultiArray, 'certificate',
                                                     qos.CONTROL)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, '/diagnostics',
                                                     qos.DIAGNOSTICS)
        # the views (docs/views.md): the certificate by name, and the path flown
        self.fields_pub = self.create_publisher(DiagnosticArray, 'certificate_fields',
                                                qos.CONTROL)
        self.flown_pub = self.create_publisher(Path, 'flown_path', qos.PATH)
        self.flown = collections.deque(maxlen=self.settings.flown_path_length)
        self.flown_latest = None      # (t_k ns, position) of the last answer
        self.flown_timer = None
        self.start_flown_timer()
        # odom and reference are taken as CDR bytes and decoded by dftc_ros.ros.wire, at a
        # third to a quarter of rclpy's cost (bench/cdr_codec.py); the topic types are the same
        self.reference_sub = self.create_subscription(
            MultiDOFJointTrajectory, 'reference', self.on_reference, qos.CONTROL, raw=True)
        # No QoS deadline is requested: publishers that offer none (most odometry sources)
        # would not match. A lost publisher is seen through liveliness, stale data by the
        # odom_timeout watchdog below.
        self.odom_sub = self.create_subscription(
            Odometry, 'odom', self.on_odometry, qos.odometry(self.settings.odom_reliability),
            raw=True, event_callbacks=SubscriptionEventCallbacks(
                liveliness=self.on_liveliness, incompatible_qos=self.on_incompatible_odometry))
        self.watchdog = self.create_timer(self.watch_period(), self.on_watchdog,
                                          clock=self.wall)
        if self.timer_mode:           # on the node clock: /clock under use_sim_time
            self.ticker = self.create_timer(self.settings.dt, self.on_tick)
        self.add_pre_set_parameters_callback(self.on_pre_set_parameters)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.get_logger().info(f'{self.settings.scheme} FTS law, dt = {self.settings.dt} s, '
                               f'sampling on {self.settings.sampling}')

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
            if len(msg.points) > self.track.capacity:
                raise DftcError(f'{len(msg.points)} points; at most {self.track.capacity} '
                                'are held: send the reference in windows')
            points = conversions.trajectory_to_points(msg, self.settings.position_limit)
        except DftcError as error:
            self.reject(f'rejected reference: {error}')
            return
        self.check_demand(points)
        self.track.add(points)
        if self.answered_ns is not None:  # forget what lies behind the loop
            self.track.forget_before(self.answered_ns)
        if self.waiting_tick is not None:           # timer sampling: a tick waits for it
            self.answer_tick()
        for k in sorted(self.pending):              # (always empty in timer sampling)
            preview = self.window(k)
            if preview is not None:
                state, arrived = self.pending.pop(k)
                self.answer(k, state, arrived, preview, waited=True)

    def on_odometry(self, data: bytes, info: dict):
        """Screen odom_k; answer it with F_k, or keep it until the preview for k arrives."""
        # the middleware's reception (system clock, ns); an RMW that does not report it gives 0
        arrived = info.get('received_timestamp') or time.time_ns()
        try:
            msg = wire.decode(data, wire.ODOMETRY)
            if not self.timer_mode:
                try:
                    k = sample_index(conversions.from_time(msg.header.stamp), self.dt_ns)
                except PreviewError as error:
                    raise PreviewError(f'{error} (sampling: odometry answers odometry on its '
                                       'grid only; for a source with its own rate and stamps, '
                                       'start the controller with -p sampling:=timer)') from None
            self.check_frame(msg.header.frame_id)
            state = conversions.odometry_to_state(msg, self.settings.position_limit,
                                                  self.settings.speed_limit)
        except DftcError as error:
            self.reject(f'rejected odometry: {error}')
            return
        if self.timer_mode:
            self.take_odometry(conversions.from_time(msg.header.stamp), state)
            return
        before = self.timeline.last
        kind = self.timeline.accept(k)
        if kind == 'refused':
            what = ('went backwards' if k < before else
                    f'is {self.seconds(k - before):.3f} s ahead of the stream')
            self.reject(f'rejected odometry: stamp {self.seconds(k):.6f} s {what} (last '
                        f'{self.seconds(before):.6f} s); taken as a jump of the clock only if '
                        'the next sample continues it')
            return
        if kind == 'resynchronised':
            self.resynchronise(before, k)
        elif kind == 'repeat' and k == self.monitor.last_k:
            if state == self.last_state and self.certificate is not None:
                # a re-sent sample (the lockstep plant does this): repeat the same answer
                self.stream_alive()
                self.force_pub.publish(self.wrench)
                self.accel_pub.publish(self.accel)
                self.certificate_pub.publish(self.certificate)
            else:
                self.reject(f'rejected odometry: stamp {self.seconds(k):.6f} s repeats with '
                            'another state')
            return
        self.stream_alive()
        preview = self.window(k)
        if preview is None:
            if not self.pending:
                self.waiting_since = self.wall.now()
                self.waiting_for = sample_stamp(k, self.dt_ns)
            self.pending[k] = (state, arrived)
            while len(self.pending) > MAX_PENDING:
                del self.pending[min(self.pending)]
            return
        self.answer(k, state, arrived, preview)

    # -- timer sampling ---------------------------------------------------------------------
    def take_odometry(self, stamp: int, state):
        """Timer sampling: keep the newest valid odometry; refuse the future and the past."""
        now = self.get_clock().now().nanoseconds
        tolerance = round(self.settings.odom_timeout * 1e9)
        self.forget_odometry_before_a_jump(now)
        if stamp > now + tolerance:
            self.reject(f'rejected odometry: stamp {stamp * 1e-9:.6f} s is '
                        f'{(stamp - now) * 1e-9:.3f} s ahead of the node clock (odom_timeout '
                        f'{self.settings.odom_timeout:g} s)')
            return
        if now - stamp > tolerance:
            self.reject(f'rejected odometry: stamp {stamp * 1e-9:.6f} s is '
                        f'{(now - stamp) * 1e-9:.3f} s behind the node clock, older than '
                        f'odom_timeout {self.settings.odom_timeout:g} s (is the source on the '
                        'same clock: use_sim_time, /clock?)')
            return
        if self.latest is not None and stamp <= self.latest[0]:
            if stamp == self.latest[0] and state == self.latest[1]:
                self.stream_alive()                  # the same sample again
                return
            self.reject(f'rejected odometry: stamp {stamp * 1e-9:.6f} s is not after the last '
                        f'one, {self.latest[0] * 1e-9:.6f} s')
            return
        if self.latest is not None:                  # how far it lies from its prediction
            b, _ = self.law.model.predict(self.latest[1].position, self.latest[1].velocity,
                                          self.force_in_effect, (stamp - self.latest[0]) * 1e-9)
            self.prediction_error = float(norm(state.position - b))
        if self.latest is not None:
            self.latest_moved = self.wall.now()      # the source's time moves on
        self.latest, self.latest_clock = (stamp, state), now
        self.stream_alive()

    def on_tick(self):
        """Timer sampling: F_k at the controller's own t_k from the latest odometry predicted."""
        self.last_tick = self.wall.now()
        now = self.get_clock().now().nanoseconds
        tick = self.clock.tick(now)
        if tick is None:
            return
        k, t_k = tick
        self.take_queued_odometry()
        if self.clock.restarted:                     # answered below, on the new grid
            self.monitor.restart()
            self.monitor.last_k = None
            self.answered_ns = None
            self.flown.clear()
            self.forget_odometry_before_a_jump(now)
            self.report(WARN, f'the node clock jumped to {now * 1e-9:.6f} s (a simulator reset '
                              'or a clock jump): the recursion restarts here')
        self.track.forget_before(t_k)                # no tick needs what lies before t_k
        self.waiting_tick = (k, t_k)
        self.answer_tick()

    def forget_odometry_before_a_jump(self, now: int):
        """Drop the newest odometry if the node clock went back since (a simulator reset)."""
        if self.latest is not None and now < self.latest_clock:
            self.latest = None

    def answer_tick(self):
        """Timer sampling: answer the waiting tick, if its odometry and reference are here."""
        k, t_k = self.waiting_tick
        if self.latest is None:
            return                                   # nothing to answer from
        preview = self.track.window(t_k, self.dt_ns, self.law.preview_points)
        if preview is None:
            if self.waiting_since is None:
                self.waiting_since, self.waiting_for = self.wall.now(), t_k
            return                                   # answered when the reference comes
        self.waiting_since = self.waiting_for = self.waiting_tick = None
        if self.in_failsafe and self.fault() is not None:
            return                                   # the failsafe's turn
        stamp, measured = self.latest
        if stamp > t_k + round(self.settings.odom_timeout * 1e9):
            return                                   # odometry from a clock ahead: refused
        self.reused_ticks += stamp == self.used_stamp
        self.used_stamp = stamp
        position, velocity = self.law.model.predict(
            measured.position, measured.velocity, self.force_in_effect, (t_k - stamp) * 1e-9)
        self.answer(k, State(position, velocity), time.time_ns(), preview, ns=t_k,
                    waited=True)

    def take_queued_odometry(self):
        """
        Take the odometry the middleware holds already, before a tick uses the latest.

        A tick and an odometry sample that became ready together are run timers first by
        rclpy's executor; taking what is queued first makes a tick under /clock use the
        odometry that reached this node before the clock moved, whatever order the executor
        would have run them in. ``rotorpy_plant`` in lockstep publishes the odometry of t_k
        before /clock = t_k; DDS does not promise that two topics arrive in the order they
        were sent, so its determinism rests on that order holding on one machine (it has in
        every run here; a tick that found older odometry would answer from its prediction
        and the ROS run would differ from the offline one: the parity tests would say so).
        """
        sub = self.odom_sub
        for _ in range(qos.CONTROL.depth):          # what the queue can hold, at most
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                return
            self.on_odometry(*taken)

    def window(self, k: int):
        """b_d at t_k, t_{k+1}, ... as the law needs them, or None while not all are held."""
        return self.track.window(sample_stamp(k, self.dt_ns), self.dt_ns,
                                 self.law.preview_points)

    def stream_alive(self):
        self.last_valid_odom = (self.get_clock().now(), self.wall.now())
        self.odometry_refused = None

    def resynchronise(self, before: int, k: int):
        """Restart the recursion: the stream's time jumped (a simulator reset, a clock jump)."""
        way = 'back' if k < before else 'forward'
        self.monitor.restart()
        self.monitor.last_k = None
        self.answered_ns = None
        self.last_state = self.certificate = None
        self.pending.clear()
        self.waiting_since = self.waiting_for = None
        if k < before:      # the points held belong to the old timeline
            self.track.clear()
            self.flown.clear()   # and the path flown to the old one
            self.flown_latest = None
        self.report(WARN, f'time jumped {way} from {self.seconds(before):.6f} s to '
                          f'{self.seconds(k):.6f} s (a simulator reset or a clock jump): the '
                          'recursion restarts here', {'t': self.seconds(k)})

    def check_demand(self, points: dict):
        """WARN while the reference asks for more thrust than the limit lets the law give."""
        limit = float(self.law.limits.max_thrust)
        if not limit or not points:
            return
        times = sorted(points)
        thrust = feedforward_thrust(self.law.model, [points[t].acceleration for t in times])
        worst = int(thrust.argmax())
        if thrust[worst] > limit:
            self.demanding = (times[-1], f'the reference demands up to {thrust[worst]:.1f} N '
                                         f'(m‖a_d − g‖ at t = {times[worst] * 1e-9:.3f} s), '
                                         f'above the thrust limit {limit:.1f} N: it cannot be '
                                         'followed')

    def on_incompatible_odometry(self, event):
        """Say on /diagnostics that an odometry publisher cannot reach the controller, and why."""
        policy = qos_policy_name_from_kind(event.last_policy_kind)
        hint = (': a best-effort source (sensor-data QoS) needs -p odom_reliability:=best_effort'
                if policy == 'RELIABILITY' and self.settings.odom_reliability == 'reliable'
                else '')
        self.report(ERROR, f'an odometry publisher on {self.odom_sub.topic_name} offers a QoS '
                           f'incompatible with the controller ({policy}): none of its messages '
                           f'reach it{hint}')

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
    def answer(self, k: int, state, arrived: int, preview, waited: bool = False,
               ns: int | None = None):
        """
        Compute and publish F_k and the certificate; report.

        ``arrived`` is the time (system clock, ns) at which the middleware received odom_k:
        the time to the force's publication, so with rclpy's wake-up, take and decode and any
        wait behind other callbacks, is reported as ``latency_p50_us``/``latency_p99_us`` on
        /diagnostics; the time from this call to the publication, the node's own work, as
        ``processing_p50_us``/``processing_p99_us``. A sample answered more than Δt after
        its reception counts as ``late``, unless it ``waited`` for its reference (that wait is
        the reference's fault, reported by ``reference_timeout``).
        """
        started = time.time_ns()
        try:
            out = self.law.force(state.position, state.velocity, preview)
        except DftcError as error:
            self.reject(f'no force for t_k = {self.seconds(k):.6f} s: {error}')
            return
        ns = sample_stamp(k, self.dt_ns) if ns is None else ns
        self.force_in_effect = out.force
        self.force_pub.publish(conversions.force_to_wrench(
            out.force, ns, self.settings.world_frame, self.wrench))
        published = time.time_ns()
        self.accel_pub.publish(conversions.acceleration_setpoint(
            self.law.model.acceleration(out.force), ns, self.settings.world_frame, self.accel))
        self.latency.add(published - arrived)
        self.processing.add(published - started)
        if not waited:
            self.late.append(published - arrived > self.dt_ns)
        recovering = self.status[0] == ERROR or self.in_failsafe
        verdict = self.monitor.judge(k, float(out.lyapunov), bool(out.saturated), ns * 1e-9,
                                     recovering)
        self.answered_ns = ns
        self.certificate = conversions.certificate_message(out, ns, verdict.rise)
        self.certificate_pub.publish(self.certificate)
        if self.settings.certificate_fields:
            self.fields_pub.publish(conversions.certificate_fields_cdr(
                (*self.certificate.data, float(norm(out.force))), ns,
                self.settings.world_frame, verdict.level))
        self.flown_latest = (ns, state.position)
        self.last_state = state
        self.waiting_since = self.wall.now() if self.pending else None
        self.waiting_for = sample_stamp(min(self.pending), self.dt_ns) if self.pending else None
        if self.in_failsafe:
            self.in_failsafe = False
            self.watchdog.timer_period_ns = round(self.watch_period() * 1e9)
        error = float(norm(out.position_error))
        late = sum(self.late)
        level, message = verdict.level, verdict.message
        if self.odometry_refused is not None:   # timer sampling on older odometry
            level, message = ERROR, ('answering from the last valid odometry while newer '
                                     f'ones are refused: {self.odometry_refused}')
        elif error > self.settings.max_position_error:
            level, message = ERROR, (f'tracking error {error:.3g} m exceeds max_position_error '
                                     f'{self.settings.max_position_error:g} m: the vehicle is '
                                     'being lost')
        elif level == OK and self.demanding is not None and ns <= self.demanding[0]:
            level, message = WARN, self.demanding[1]
        elif level == OK and self.prediction_error > self.settings.prediction_tolerance:
            level, message = WARN, (f'odometry {self.prediction_error:.3g} m from where the '
                                    'model predicted it (prediction_tolerance '
                                    f'{self.settings.prediction_tolerance:g} m): a disturbance, '
                                    'a model error or odometry that jumped')
        elif level == OK and late > LATE_SHARE * len(self.late) and len(self.late) >= 20:
            level, message = WARN, (f'answered late: {late} of the last {len(self.late)} '
                                    f'samples took longer than Δt = {self.settings.dt:g} s '
                                    'from reception to force')
        values = {'t': ns * 1e-9, 'V': float(out.lyapunov), 'position_error': error,
                  'gaps': self.monitor.gaps, 'rejected': self.rejected, 'late': late}
        if self.timer_mode:
            values.update(reused_odometry=self.reused_ticks,
                          prediction_error=self.prediction_error)
        self.report(level, message, values)

    # -- the flown path (docs/views.md) -----------------------------------------------------
    def start_flown_timer(self):
        """(Re)start the wall timer of flown_path at flown_path_period; none at 0."""
        period = self.settings.flown_path_period
        if self.flown_timer is not None:
            if period > 0 and self.flown_timer.timer_period_ns == round(period * 1e9):
                return
            self.destroy_timer(self.flown_timer)
            self.flown_timer = None
        if period > 0:
            self.flown_timer = self.create_timer(period, self.on_flown_timer, clock=self.wall)

    def on_flown_timer(self):
        """Add the last answered position to flown_path (if new) and publish the path."""
        latest = self.flown_latest
        if latest is None or (self.flown and self.flown[-1][0] == latest[0]):
            return
        self.flown.append(latest)
        stamps = np.array([ns for ns, _ in self.flown], dtype=np.int64)  # exact: not floats
        self.flown_pub.publish(conversions.path_cdr(
            stamps, np.array([p for _, p in self.flown]), self.settings.world_frame, latest[0]))

    def on_watchdog(self):
        """
        Stale odometry or a missing reference: the failsafe output every Δt until both are back.

        Odometry is stale when none was valid for ``odom_timeout`` on the node clock or on the
        steady clock; the reference is missing when a sample waited ``reference_timeout``
        (steady) for its points. The first look that finds a fault only marks it: the second,
        odom_timeout/10 later, acts (a stalled machine reads its queued odometry in between).
        """
        self.publish_status()            # a change held back by the rate limit, or the
        #                                  once-a-period report of an idle controller
        if self.last_valid_odom is None:
            return
        reason = self.fault()
        if reason is None:
            self.suspect = False
            return
        if not (self.suspect or self.in_failsafe):
            self.suspect = True
            return
        if not self.in_failsafe:
            self.in_failsafe = True
            self.watchdog.timer_period_ns = self.dt_ns
            self.timeline.restart()  # after a loss, the stream may resume anywhere
        self.monitor.restart()  # the recursion restarts from the next valid sample
        hold = self.settings.failsafe == 'hold'
        force = self.law.model.hover_force if hold else np.zeros(3)
        self.force_in_effect = force
        stamp = self.get_clock().now().nanoseconds
        if self.timer_mode and self.clock.k is not None:
            # at the last tick handled, never at a tick time the ticker has not seen: a
            # lockstep plant takes the command stamped t_k as the answer to its tick
            stamp = min(stamp, self.clock.start + self.clock.k * self.dt_ns)
        self.force_pub.publish(conversions.force_to_wrench(
            force, stamp, self.settings.world_frame, WrenchStamped()))
        self.accel_pub.publish(conversions.acceleration_setpoint(
            self.law.model.acceleration(force), stamp, self.settings.world_frame))
        self.report(ERROR, f'{reason}; failsafe {self.settings.failsafe}')

    def fault(self) -> str | None:
        """Why the controller cannot answer now, or None."""
        node_time, steady_time = self.last_valid_odom
        now, steady = self.get_clock().now(), self.wall.now()
        node_age = (now - node_time).nanoseconds * 1e-9
        steady_age = (steady - steady_time).nanoseconds * 1e-9
        timeout = self.settings.odom_timeout
        if (self.timer_mode and (steady - self.last_tick).nanoseconds * 1e-9 > timeout
                and self.latest_moved is not None
                and (steady - self.latest_moved).nanoseconds * 1e-9 <= timeout):
            # (odometry that repeats one stamp while the clock stands still is a paused
            # simulation, as a lockstep plant waiting for ~/start: no fault)
            return ('the sample clock does not tick: no timer tick for more than odom_timeout '
                    f'{timeout:g} s on the steady clock while odometry comes with newer stamps '
                    '(use_sim_time without /clock?)')
        if node_age > timeout or steady_age > timeout:
            clock = 'node' if node_age > timeout else 'steady'
            stopped = ('; the node clock has not moved since (use_sim_time without /clock?)'
                       if clock == 'steady' and now == node_time else '')
            return (f'stale odometry: none valid for {max(node_age, steady_age):.2f} s on the '
                    f'{clock} clock (odom_timeout {timeout:g} s){stopped}')
        if self.waiting_since is not None:
            waited = (steady - self.waiting_since).nanoseconds * 1e-9
            if waited > self.settings.reference_timeout:
                t_wait = self.waiting_for
                span = self.track.span()
                if span:
                    first, last = span
                    holds = f'the reference holds t = {first * 1e-9:.3f} ... {last * 1e-9:.3f} s'
                    if not first <= t_wait <= last + 10 ** 9:
                        holds += ('; is trajectory_publisher on the same clock as the odometry '
                                  '(use_sim_time)?')
                else:
                    holds = 'no reference received (is trajectory_publisher running?)'
                return (f'no reference for t_k = {t_wait * 1e-9:.6f} s for {waited:.2f} s '
                        f'(reference_timeout {self.settings.reference_timeout:g} s): {holds}')
        return None

    def max_jump(self) -> int:
        """Return the samples beyond which a stamp is a jump of the stream, not a gap in it."""
        return max(1, math.ceil(max(MAX_JUMP, 10 * self.settings.odom_timeout)
                                / self.settings.dt))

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
        self.timeline.max_gap = self.max_jump()
        if self.flown.maxlen != self.settings.flown_path_length:
            self.flown = collections.deque(self.flown, maxlen=self.settings.flown_path_length)
        self.start_flown_timer()
        self.watchdog.timer_period_ns = (self.dt_ns if self.in_failsafe
                                         else round(self.watch_period() * 1e9))
        self.get_logger().info('parameters changed: ' + ', '.join(
            f'{p.name} = {p.value}' for p in params))

    def reject(self, reason: str):
        self.rejected += 1
        if reason.startswith('rejected odometry'):
            self.odometry_refused = reason   # until a valid one comes: answers say so
        self.report(ERROR, reason, {'rejected': self.rejected})

    def report(self, level: int, message: str, values: dict | None = None):
        """Take the status; publish /diagnostics when :meth:`publish_status` finds it due."""
        changed = (level, message) != self.status
        if level == ERROR and changed:
            self.get_logger().error(message, throttle_duration_sec=1.0)
        elif level == WARN and level > self.status[0]:
            self.get_logger().warn(message, throttle_duration_sec=1.0)
        self.status, self.status_values = (level, message), values or {}
        self.publish_status()

    def publish_status(self):
        """
        Publish the status if it is due: at once above the level last published, else once.

        A status above the last published level goes out at once; any other change at most
        every DIAGNOSTICS_MIN_PERIOD (a message naming t_k changes every sample, and a tick
        that flips between a gap's WARN and OK would flood the topic), the watchdog
        publishing a change still pending within that period; an unchanged status once a
        DIAGNOSTICS_PERIOD.
        """
        now = self.wall.now()
        since = (math.inf if self.last_diagnostics is None
                 else (now - self.last_diagnostics).nanoseconds * 1e-9)
        level, message = self.status
        above = self.published is None or level > self.published[0]
        due = (above or since >= DIAGNOSTICS_PERIOD
               or (self.status != self.published and since >= DIAGNOSTICS_MIN_PERIOD))
        if not due:
            return
        self.last_diagnostics, self.published = now, self.status
        values = {**self.status_values, **self.latency.report('latency'),
                  **self.processing.report('processing')}
        self.diagnostics_pub.publish(conversions.diagnostics(
            f'{self.get_fully_qualified_name()}: FTS law', level, message, self.get_namespace(),
            values, self.get_clock().now().to_msg()))


def main(args=None):
    """Entry point of ``fts_controller``."""
    sys.exit(run_node(FTSControllerNode, 'fts_controller', args))


if __name__ == '__main__':
    main()
