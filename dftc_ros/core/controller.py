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
The controller loop: what ``fts_controller`` answers to each input, with no ROS in it.

:class:`ControllerLoop` takes odometry samples, reference points, timer ticks and watchdog
looks, each with the clock readings the caller made (node clock and steady clock, integer
ns: nothing here reads a clock), and returns the :class:`Command` s to publish; its
:attr:`~ControllerLoop.status` is the one the node reports on /diagnostics, with a stable
``code`` that the decisions key on (never the message text). The node decodes, calls this
and publishes; the same object flies the offline stream scenarios, so a behaviour tested here
is the node's.

Rules (docs/reliability.md):

- One stamp, one force: a failsafe output answers the oldest sample still waiting (the law
  then never answers it), or else is stamped after every stamp already sent.
- The failsafe takes over a vehicle the law has flown: before the first answer since start
  (or since time jumped back) nothing is published, the status says what is missing.
- Odometry stale on the node clock or on the steady clock (``odom_timeout``), or a sample
  that waited ``reference_timeout`` (steady) for its reference, is a fault; the second look
  in a row acts (a stalled machine reads its queued odometry in between).
- A stream that resumes behind the last answer (a simulator reset, a clock set back) is a
  new timeline: the recursion restarts there, the points held stay until replaced.
"""

from __future__ import annotations

import bisect
import collections
import dataclasses
from dataclasses import dataclass, field
import math

from dftc_ros.core import envelope
from dftc_ros.core.errors import DftcError, PreviewError
from dftc_ros.core.laws import feedforward_thrust, ignored_gains, LawOutput
from dftc_ros.core.model import norm, State
from dftc_ros.core.monitor import CertificateMonitor, ERROR, OK, Quantiles, WARN
from dftc_ros.core.timing import dt_nanoseconds, sample_index, SampleClock, Timeline
from dftc_ros.core.trajectory import ReferenceTrack
import numpy as np

MAX_PENDING = 50  # odometry samples held while their preview has not arrived
MAX_JUMP = 10.0  # s, or 10 odom_timeout if longer: a stamp farther from the stream is a jump
LATE_WINDOW = 100  # answers over which the share of late ones is judged
LATE_SHARE = 0.05  # WARN when more of the last LATE_WINDOW answers came later than Δt
LATENCY_WINDOW = 1000  # samples over which /diagnostics reports the latency quantiles
WATCHDOG_DIVISIONS = 10  # the stale-odometry check runs every odom_timeout / 10
DIAGNOSTICS_PERIOD = 1_000_000_000  # ns, steady: /diagnostics at least this often
DIAGNOSTICS_MIN_PERIOD = 100_000_000  # ns, steady: a change at the same level, at most this often
SECOND = 1e-9  # s per ns
LOG_PERIOD = 1_000_000_000  # ns, steady: at most one log line of a level this often
AHEAD_TOLERANCE = 100_000_000  # ns: odometry stamped further ahead of the node clock is refused
#: s: timer sampling on odometry older than this on arrival is WARN ``odometry_late``: it is
#: rolled forward, right for latency, wrong for a source clock behind this node's, and no
#: stream tells the two apart without a time sync (issue 17: never a wrong prediction, OK)
LATE_ODOMETRY = 0.1
MODEL_NOISE = 1e-9  # m: a model error below this is rounding (the plant is the law's model)
ROUNDING = 1e-15  # m per m of position (4.5 ulp): the smallest error a sample carries
SENT_WINDOW = 4096  # commands kept for the prediction of late odometry
MAX_SEQUENCE_GAP = 1000  # publication sequence numbers a source may skip (lost messages)


def setting_warnings(settings) -> list[str]:
    """Return what to say once of a setting: outside the envelope flown, raw gains unused."""
    outside = envelope.outside(settings)
    return ([outside] if outside else []) + ignored_gains(settings)


@dataclass(frozen=True)
class Status:
    """A level (OK, WARN, ERROR), a stable ``code``, the reason, and values by name."""

    level: int
    code: str
    message: str
    values: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True, eq=False)
class Command:
    """
    One output to publish: F (N) and a = F/m + g (m/s²), world frame, stamped ``stamp`` ns.

    ``kind`` is ``law`` (with ``output``, the certificate's ``rise`` 𝒱_k - 𝒱_{k-1} and the
    ``position`` answered), ``repeat`` (a re-sent sample: publish the last command again) or
    ``failsafe``. ``arrived`` is the sample's reception (system clock, ns) and ``waited`` says
    it waited for its reference, for the latency figures.
    """

    kind: str
    stamp: int
    force: np.ndarray
    acceleration: np.ndarray
    output: LawOutput | None = None
    rise: float = 0.0
    position: np.ndarray | None = None
    arrived: int = 0
    waited: bool = True


class ControllerLoop:
    """
    The controller's decisions for one law and one ``ControllerSettings``.

    Parameters
    ----------
    settings : ControllerSettings
        Checked settings (``dt``, ``sampling``, the timeouts, the failsafe, the limits).
    law : DiscreteFTSLaw or SampledContinuousFTSLaw
        The law they select (``core.laws.law_from``).

    """

    def __init__(self, settings, law):
        self.settings, self.law = settings, law
        self.dt_ns = dt_nanoseconds(settings.dt)
        self.timer_mode = settings.sampling == 'timer'
        self.track = ReferenceTrack()
        self.timeline = Timeline(self.max_jump())
        self.clock = SampleClock(self.dt_ns, self.max_jump())
        self.monitor = CertificateMonitor()
        self.pending = {}             # k -> (State, arrived): odometry waiting for its preview
        self.waiting_tick = None      # timer sampling: (k, t_k) of a tick not answered yet
        self.waiting_since = None     # steady ns since which a sample waits for its reference
        self.last = None              # (Command, State answered) of the last output
        self.last_steady = 0          # the steady clock when it went out, ns
        self.answered = None          # the stamp of the last sample answered, ns
        self.engaged = False          # the law has answered since start / a jump back
        self.latest = None            # timer sampling: (stamp, State, node ns) newest odometry
        self.latest_moved = None      # steady ns the newest odometry's stamp last moved on
        self.last_tick = None         # steady ns of the last tick
        self.used_stamp = None
        self.sent = collections.deque(maxlen=SENT_WINDOW)  # (stamp, F) of the commands sent
        self.reused_ticks = 0
        self.prediction_error = 0.0
        self.age = 0.0                # s, node clock on arrival - stamp of the newest odometry
        self.last_valid = None        # (node ns, steady ns) of the last valid odometry
        self.refused = None           # the last odometry refused since the last valid one
        self.suspect = self.in_failsafe = False
        self.demanding = None         # (last t ns, message) of a reference beyond the limits
        self.rejected = 0
        self.sequence = {}            # input -> publication sequence number of its source
        self.publishers = {}          # input -> the publishers the node sees on it (names)
        self.source_left = False      # the node saw no odometry publisher at its last look
        self.late = collections.deque(maxlen=LATE_WINDOW)
        self.latency = Quantiles(LATENCY_WINDOW)     # ns, odom received -> force out
        self.processing = Quantiles(LATENCY_WINDOW)  # ns, the law's call -> force out
        self.status = Status(OK, 'waiting', 'waiting for odometry')
        self.published = None         # (Status, steady ns) last due on /diagnostics
        self.outbox = []              # statuses due on /diagnostics, not yet published
        self.now = 0                  # the steady clock at the latest input, ns
        self.log = []                 # (level, message) for the node's logger
        self.logged = {}              # level -> steady ns of its last line
        self.log += [(WARN, m) for m in setting_warnings(settings)]   # once, at start-up

    # -- settings ---------------------------------------------------------------------------
    def configure(self, settings, law) -> None:
        """Take a checked change of the settings (``dt`` and ``sampling`` are read-only)."""
        before = setting_warnings(self.settings)
        self.settings, self.law = settings, law
        self.timeline.max_gap = self.clock.max_jump = self.max_jump()
        self.log += [(WARN, m) for m in setting_warnings(settings) if m not in before]

    def max_jump(self) -> int:
        """Return the samples beyond which a stamp is a jump of the stream, not a gap in it."""
        return max(1, math.ceil(max(MAX_JUMP, 10 * self.settings.odom_timeout)
                                / self.settings.dt))

    def watch_period(self) -> int:
        """Period of the watchdog's looks, ns: Δt in failsafe, else odom_timeout/10 (≥ Δt)."""
        if self.in_failsafe:
            return self.dt_ns
        return round(max(self.settings.dt, self.settings.odom_timeout / WATCHDOG_DIVISIONS) * 1e9)

    # -- inputs -----------------------------------------------------------------------------
    def refuse(self, what: str, reason: str, values: dict | None = None) -> list:
        """
        Refuse an input that could not be decoded or broke a rule: ERROR, no output.

        ``values`` are the numbers of the refusal (the stamp, how far off): the reason names
        the rule, so that a stream of refused messages keeps one message.
        """
        self.rejected += 1
        code = f'rejected_{what}'
        message = f'rejected {what}: {reason}'
        if what == 'odometry':
            self.refused = message   # until a valid one comes: answers say so
        self.report(ERROR, code, message, {'rejected': self.rejected, **(values or {})})
        return []

    def foreign(self, what: str, sequence: int | None) -> list | None:
        """
        Refuse a message of a second source on ``what`` (odometry, reference), or None.

        Each publisher numbers its messages 1, 2, 3, ... (DDS's publication sequence number);
        the loop keeps to the source it flies on, whose numbers grow by at most
        MAX_SEQUENCE_GAP, and refuses messages of any other (a misconfigured bridge, a
        spoofer) with ERROR naming the publishers. A stream lost for odom_timeout may come
        back from a new source (a restarted publisher).
        """
        last = self.sequence.get(what)
        if sequence is None or last is None or 0 < sequence - last <= MAX_SEQUENCE_GAP:
            if sequence is not None:
                self.sequence[what] = sequence
            return None
        names = self.publishers.get(what) or 'see ros2 topic info -v'
        return self.refuse(what, 'a second source publishes on it (its message numbers are '
                           f'not those of the one flown on; publishers: {names}): ignored '
                           'until it leaves', {'sequence': sequence, 'flown_sequence': last})

    def odometry(self, stamp: int, frame_id: str, state: State, node_ns: int, steady_ns: int,
                 arrived: int = 0) -> list:
        """Odometry of ``stamp`` ns: answer it, hold it for its reference, or refuse it."""
        self.now = steady_ns
        if frame_id != self.settings.world_frame:
            return self.refuse('odometry', self._frame(frame_id))
        if self.timer_mode:
            return self._take_latest(stamp, state, node_ns, steady_ns)
        try:
            k = sample_index(stamp, self.dt_ns)
        except PreviewError as error:
            return self.refuse('odometry', f'{error} (sampling: odometry answers odometry on '
                               'its grid only; for a source with its own rate and stamps, start '
                               'the controller with -p sampling:=timer)')
        before = self.timeline.last
        kind = self.timeline.accept(k)
        if kind == 'refused':
            what = 'went backwards' if k < before else 'is ahead of the stream'
            return self.refuse('odometry', f'the stamp {what} (the values stamp, last_t); '
                               'taken as a jump of the clock only if the next sample continues '
                               'it', {'stamp': stamp * SECOND,
                                      'last_t': before * self.settings.dt})
        if kind == 'resynchronised' or (before is None and self.answered is not None
                                        and stamp < self.answered):
            self._restart_timeline(before, k)   # a reset (or a clock set back) after a loss
        elif kind == 'repeat' and self.last is not None and stamp == self.last[0].stamp:
            if state != self.last[1]:
                return self.refuse('odometry', 'a stamp repeats with another state',
                                   {'stamp': stamp * SECOND})
            self._alive(node_ns, steady_ns)     # a re-sent sample: the same answer again
            return [dataclasses.replace(self.last[0], kind='repeat')]
        self._alive(node_ns, steady_ns)
        preview = self.track.window(stamp, self.dt_ns, self.law.preview_points)
        if preview is None:
            if self.waiting_since is None:
                self.waiting_since = steady_ns
            self.pending[k] = (state, arrived)
            while len(self.pending) > MAX_PENDING:
                del self.pending[min(self.pending)]
            return []
        return self._answer(stamp, state, preview, arrived, waited=False)

    def reference(self, frame_id: str, points: dict, node_ns: int, steady_ns: int) -> list:
        """Hold reference points ({t ns: ReferencePoint}); answer what waited for them."""
        self.now = steady_ns
        if frame_id != self.settings.world_frame:
            return self.refuse('reference', self._frame(frame_id))
        if len(points) < self.law.preview_points:
            return self.refuse('reference', f'{len(points)} points; the '
                               f'{self.settings.scheme} law needs {self.law.preview_points} '
                               f'(t_k ... t_k+{self.law.preview_points - 1})')
        if len(points) > self.track.capacity:
            return self.refuse('reference', f'{len(points)} points; at most '
                               f'{self.track.capacity} are held: send the reference in windows')
        self._check_demand(points)
        self.track.add(points)
        if self.waiting_tick is not None:
            return self._answer_tick(node_ns, steady_ns)
        commands = []
        for k in sorted(self.pending):
            stamp = k * self.dt_ns
            preview = self.track.window(stamp, self.dt_ns, self.law.preview_points)
            if preview is None or k not in self.pending:
                continue
            state, arrived = self.pending.pop(k)
            commands += self._answer(stamp, state, preview, arrived)
        return commands

    def tick(self, node_ns: int, steady_ns: int) -> list:
        """Timer sampling: F_k at the controller's own t_k from the latest odometry predicted."""
        self.now = steady_ns
        self.last_tick = steady_ns
        tick = self.clock.tick(node_ns)
        if tick is None:
            return []
        if self.clock.restarted:                     # answered below, on the new grid
            self.monitor.restart()
            self.monitor.last_k = None
            self.engaged = False
            self.sent.clear()
            if self.latest is not None and node_ns < self.latest[2]:
                self.latest = None
            self.report(WARN, 'time_jump', f'the node clock jumped to {node_ns * SECOND:.6f} s '
                        '(a simulator reset or a clock jump): the recursion restarts here',
                        event=True)
        self.track.forget_before(tick[1])            # no tick needs what lies before t_k
        self.waiting_tick = tick
        return self._answer_tick(node_ns, steady_ns)

    def watch(self, node_ns: int, steady_ns: int, sources: int | None = None) -> list:
        """
        Look for a fault: the failsafe output while one lasts (two looks in a row).

        ``sources`` is the number of odometry publishers the node sees (None: not known). A
        source that left (none, after odometry came: the bundled plants at ``t_final``) ends
        the run: once odometry is stale, the state is WARN ``idle``, not the ERROR of a source
        that stays but stops; the failsafe output goes on as set. A source that comes back
        is a new one (its messages numbered from 1).

        Returns the failsafe command (none before the law's first answer), or nothing.
        """
        self.now = steady_ns
        if self.last_valid is None:
            return []
        if sources is not None:
            self.source_left = sources == 0
            if self.source_left:
                self.sequence.pop('odometry', None)
        reason = self._fault(node_ns, steady_ns)
        if reason is None:
            self.suspect = False
            return []
        if not (self.suspect or self.in_failsafe):
            self.suspect = True
            return []
        code, message = reason
        level = WARN if code == 'idle' else ERROR
        values = self._fault_values(node_ns, steady_ns)   # before the failsafe answers
        if not self.in_failsafe:
            self.in_failsafe = True
            if code != 'no_reference':
                self.timeline.restart()  # after a loss, the stream may resume anywhere
                self.sequence.pop('odometry', None)   # from a new source, too
        self.monitor.restart()           # the recursion restarts from the next valid sample
        if not self.engaged or self.settings.failsafe == 'silent':
            why = ("silent: no setpoint, the autopilot's own failsafe acts"
                   if self.engaged else 'nothing published: the law has not flown the vehicle '
                   'yet')
            self.report(level, code, f'{message}; {why}', values)
            return []
        force = (self.law.model.hover_force if self.settings.failsafe == 'hold'
                 else np.zeros(3))
        stamp, state = self._failsafe_stamp(node_ns, steady_ns)
        command = Command('failsafe', stamp, force, self.law.model.acceleration(force))
        self.last, self.last_steady = (command, state), steady_ns
        if state is not None:                  # it answered a sample that waited
            self.answered = stamp
        self.sent.append((stamp, force))
        self.report(level, code, f'{message}; failsafe {self.settings.failsafe}', values)
        return [command]

    def publisher_lost(self) -> list:
        """Report that the odometry publisher's liveliness was lost."""
        if self.last_valid is not None:
            self.report(ERROR, 'publisher_lost', 'odometry publisher lost (liveliness)')
        return []

    def incompatible_odometry(self, topic: str, policy: str) -> list:
        """Report an odometry publisher whose QoS the subscription cannot match."""
        hint = (': a best-effort source (sensor-data QoS) needs -p odom_reliability:=best_effort'
                if policy == 'RELIABILITY' and self.settings.odom_reliability == 'reliable'
                else '')
        self.report(ERROR, 'incompatible_qos', f'an odometry publisher on {topic} offers a QoS '
                    f'incompatible with the controller ({policy}): none of its messages reach '
                    f'it{hint}')
        return []

    def took(self, command: Command, started: int, published: int,
             node_ns: int | None = None) -> None:
        """
        Take the times (system clock, ns) of a law command's computation and publication.

        An answer is late when it took longer than Δt from reception and the stream moved
        on meanwhile: ``node_ns``, the node clock at publication, lies more than Δt past its
        t_k. In lockstep the simulated clock waits for the answer (a loaded machine slows
        the run, it does not make an answer late); on the wall clock both say the same.
        """
        self.latency.add(published - (command.arrived or started))
        if not command.waited:
            self.late.append(published - command.arrived > self.dt_ns and (
                node_ns is None or node_ns - command.stamp > self.dt_ns))
        self.processing.add(published - started)

    # -- status -----------------------------------------------------------------------------
    def report(self, level: int, code: str, message: str, values: dict | None = None,
               event: bool = False) -> None:
        """
        Take the status; a WARN or an ERROR that is news (another message) goes to the log.

        At most one line a second of each level (rclpy's own throttle looks up its caller's
        source file first: 1.5 ms a call, more than a sample at 1 kHz).

        An ``event`` (a time jump: a state that the next answer replaces at once) is logged
        and published whatever the rate limit, so that it is never lost.
        """
        if (event or (level >= WARN and message != self.status.message)) and (
                self.now - self.logged.get(level, -LOG_PERIOD) >= LOG_PERIOD):
            self.log.append((level, message))
            self.logged[level] = self.now
        self.status = Status(level, code, message, values or {})
        self._publish_if_due(self.now, event)

    def diagnostics(self, steady_ns: int) -> list:
        """
        Return the statuses to publish now, with their values (and empty the list).

        A status is due at once above the level last published, any other change at most
        every 0.1 s (a message naming t_k changes every sample), an unchanged status once a
        second: each status is judged when it is taken, as the node publishes right after.
        """
        self._publish_if_due(steady_ns)
        due, self.outbox = self.outbox, []
        return due

    def _publish_if_due(self, steady_ns: int, now: bool = False) -> None:
        status = self.status
        if self.published is not None and not now:
            last, when = self.published
            since = steady_ns - when
            if not (status.level > last.level or since >= DIAGNOSTICS_PERIOD
                    or (status != last and since >= DIAGNOSTICS_MIN_PERIOD)):
                return
        self.published = (status, steady_ns)
        self.outbox.append(Status(status.level, status.code, status.message, {
            **status.values, **self.latency.report('latency'),
            **self.processing.report('processing')}))

    # -- the law ----------------------------------------------------------------------------
    def _answer(self, stamp: int, state: State, preview, arrived: int = 0,
                waited: bool = True) -> list:
        """F_k of the law at t_k = ``stamp`` for ``state``; the status of the answer."""
        try:
            out = self.law.force(state.position, state.velocity, preview)
        except DftcError as error:
            return self.refuse('odometry', f'no force for this sample: {error}',
                               {'stamp': stamp * SECOND})
        k = round(stamp / self.dt_ns)
        if not self.timer_mode:                  # the model's own step to this sample
            self.prediction_error = self._model_error(stamp, state)
        recovering = self.status.level == ERROR or self.in_failsafe
        verdict = self.monitor.judge(k, float(out.lyapunov), bool(out.saturated),
                                     stamp * SECOND, recovering)
        command = Command('law', stamp, out.force, self.law.model.acceleration(out.force), out,
                          verdict.rise, state.position, arrived, waited)
        self.last, self.last_steady, self.engaged = (command, state), self.now, True
        self.answered = stamp
        self.sent.append((stamp, out.force))
        self.track.forget_before(stamp)
        for k in [k for k in self.pending if k * self.dt_ns <= stamp]:
            del self.pending[k]       # older samples waiting: the vehicle is past them
        self.waiting_since = self.waiting_since if self.pending else None
        self.in_failsafe = False
        self._judge(command, verdict)
        return [command]

    def _model_error(self, stamp: int, state: State) -> float:
        """
        ‖b_k − b̂_k‖ + Δt‖v_k − v̂_k‖, m: sample k against eq. (4) from the answer of k−1.

        b̂_k = b_{k−1} + Δt v_{k−1}, v̂_k = v_{k−1} + Δt (g + F_{k−1}/m); 0 without an answer
        of k−1 (and on the LGVI model itself, to rounding).
        """
        if self.last is None or self.last[0].kind != 'law' or (
                self.last[0].stamp != stamp - self.dt_ns):
            return 0.0
        command, before = self.last
        dt = self.settings.dt
        b = before.position + dt * before.velocity
        v = before.velocity + dt * self.law.model.acceleration(command.force)
        return float(norm(state.position - b) + dt * norm(state.velocity - v))

    def _judge(self, command: Command, verdict) -> None:
        out, stamp = command.output, command.stamp
        error = float(norm(out.position_error))
        late = sum(self.late)
        level, code, message = verdict.level, verdict.code, verdict.message
        if code == 'lyapunov_rise' and self._explained(command, self.prediction_error):
            level, code, message = OK, 'tracking', 'tracking'
        if self.refused is not None:               # timer sampling on older odometry
            level, code, message = ERROR, 'answering_old_odometry', (
                'answering from the last valid odometry while newer ones are refused: '
                f'{self.refused}')
        elif error > self.settings.max_position_error:
            level, code, message = ERROR, 'tracking_error', (
                'tracking error (the value position_error) exceeds max_position_error '
                f'{self.settings.max_position_error:g} m: the vehicle is being lost')
        elif level == OK and self.demanding is not None and stamp <= self.demanding[0]:
            level, code, message = WARN, 'demand', self.demanding[1]
        elif level == OK and self.prediction_error > self.settings.prediction_tolerance:
            level, code, message = WARN, 'prediction', (
                'odometry farther from where the model predicted it (the value model_error) '
                f'than prediction_tolerance {self.settings.prediction_tolerance:g} m: a '
                'disturbance, a model error or odometry that jumped')
        elif level == OK and self.timer_mode and self.age > LATE_ODOMETRY:
            level, code, message = WARN, 'odometry_late', (
                f'odometry arrives more than {LATE_ODOMETRY:g} s after its stamp (the value '
                'odometry_age_s): rolled forward to the tick, which is right for latency and '
                "wrong for a source whose clock is behind this node's (synchronise the hosts: "
                'chrony or PTP)')
        elif level == OK and late > LATE_SHARE * len(self.late) and len(self.late) >= 20:
            level, code, message = WARN, 'late', (
                f'answered late: more than {LATE_SHARE:.0%} of the last samples (the value '
                f'late) took longer than Δt = {self.settings.dt:g} s from reception to force')
        values = {'t': stamp * SECOND, 'V': float(out.lyapunov), 'position_error': error,
                  'gaps': self.monitor.gaps, 'rejected': self.rejected, 'late': late,
                  'V_rise': max(command.rise, 0.0), 'model_error': self.prediction_error}
        if self.timer_mode:
            values.update(reused_odometry=self.reused_ticks,
                          prediction_error=self.prediction_error, odometry_age_s=self.age)
        self.report(level, code, message, values)

    def _explained(self, command: Command, model_error: float) -> bool:
        """
        Whether a rise of 𝒱 is what the model error explains, not news (docs/model.md).

        𝒱 falls by eqs. (29)-(30) on the model. A vehicle off the model by more than rounding
        and by no more than prediction_tolerance makes it rise by what that error carries into
        l_k; any error, rounding included, explains a 𝒱 no larger than the law's floor for
        an error of that size (the β-term is not Lipschitz at b̃ = 0).
        """
        if model_error > self.settings.prediction_tolerance:
            return False
        error = max(model_error, ROUNDING * (1.0 + float(norm(command.position))))
        return (model_error > MODEL_NOISE
                or float(command.output.lyapunov) <= self.law.lyapunov_floor(error))

    # -- timer sampling ---------------------------------------------------------------------
    def _take_latest(self, stamp: int, state: State, node_ns: int, steady_ns: int) -> list:
        """Timer sampling: keep the newest valid odometry; refuse the future and the past."""
        tolerance = round(self.settings.odom_timeout * 1e9)
        timeout = self.settings.odom_timeout
        if self.latest is not None and node_ns < self.latest[2]:
            self.latest = None                       # the node clock went back since
        ahead = max(AHEAD_TOLERANCE, 2 * self.dt_ns)  # (a /clock may come just after)
        if stamp > node_ns + ahead:
            return self.refuse('odometry', 'the stamp is ahead of the node clock on arrival '
                               '(by the value offset_s): the clocks of the source and of this '
                               'node disagree (synchronise them, e.g. chrony or PTP, or stamp '
                               'on arrival); odometry from the future cannot be predicted to a '
                               'tick', {'stamp': stamp * SECOND,
                                        'offset_s': (stamp - node_ns) * SECOND})
        self.age = (node_ns - stamp) * SECOND     # latency, or a clock behind: a value
        if node_ns - stamp > tolerance:
            return self.refuse('odometry', 'the stamp is behind the node clock (by the value '
                               f'offset_s), older than odom_timeout {timeout:g} s (is the '
                               'source on the same clock: use_sim_time, /clock?)',
                               {'stamp': stamp * SECOND,
                                'offset_s': (stamp - node_ns) * SECOND})
        if self.latest is not None and stamp <= self.latest[0]:
            if stamp == self.latest[0] and state == self.latest[1]:
                self._alive(node_ns, steady_ns)      # the same sample again
                return []
            return self.refuse('odometry', 'the stamp is not after the last one (the values '
                               'stamp, last_t)', {'stamp': stamp * SECOND,
                                                  'last_t': self.latest[0] * SECOND})
        if self.latest is not None:                  # how far it lies from its prediction
            b, _ = self._predict(self.latest[0], self.latest[1], stamp)
            self.prediction_error = float(norm(state.position - b))
            self.latest_moved = steady_ns            # the source's time moves on
        self.latest = (stamp, state, node_ns)
        self._alive(node_ns, steady_ns)
        return []

    def _answer_tick(self, node_ns: int, steady_ns: int) -> list:
        """Timer sampling: answer the waiting tick, if its odometry and reference are here."""
        k, t_k = self.waiting_tick
        if self.latest is None:
            return []                                # nothing to answer from
        preview = self.track.window(t_k, self.dt_ns, self.law.preview_points)
        if preview is None:
            if self.waiting_since is None:
                self.waiting_since = steady_ns
            return []                                # answered when the reference comes
        stamp, measured, _ = self.latest
        if stamp > t_k + round(self.settings.odom_timeout * 1e9):
            return []                                # odometry from a clock ahead: refused
        if t_k - stamp > round(self.settings.max_prediction * 1e9):
            return []                                # too old to predict: the watchdog's
        self.waiting_tick = None
        if self.in_failsafe and self._fault(node_ns, steady_ns) is not None:
            self.waiting_tick = (k, t_k)
            return []                                # the failsafe's turn
        self.reused_ticks += stamp == self.used_stamp
        self.used_stamp = stamp
        position, velocity = self._predict(stamp, measured, t_k)
        return self._answer(t_k, State(position, velocity), preview)

    def _predict(self, stamp: int, state: State, t: int):
        """
        (b, v) at t ns from ``state`` at ``stamp``, rolled over the commands sent since.

        Each command acts from its stamp to the next one's (a zero-order hold; in timer
        sampling a command's stamp is the tick that sent it), so odometry one tick old is
        predicted exactly on the model and odometry D old over the D/Δt commands since.
        """
        b, v = state.position, state.velocity
        sent = self.sent
        i = max(0, bisect.bisect_right(sent, stamp, key=lambda c: c[0]) - 1)
        start = stamp
        while True:
            force = sent[i][1] if sent and sent[i][0] <= start else np.zeros(3)
            end = sent[i + 1][0] if i + 1 < len(sent) else t
            end = min(max(end, start), t)
            b, v = self.law.model.predict(b, v, force, (end - start) * SECOND)
            if end >= t:
                return b, v
            start, i = end, i + 1

    # -- faults -----------------------------------------------------------------------------
    def _fault(self, node_ns: int, steady_ns: int) -> tuple[str, str] | None:
        """(code, reason) of why the loop cannot answer now, or None."""
        node_time, steady_time = self.last_valid
        timeout = self.settings.odom_timeout
        node_age, steady_age = (node_ns - node_time) * SECOND, (steady_ns - steady_time) * SECOND
        if (self.timer_mode and self.last_tick is not None
                and (steady_ns - self.last_tick) * SECOND > timeout
                and self.latest_moved is not None
                and (steady_ns - self.latest_moved) * SECOND <= timeout):
            # (odometry that repeats one stamp while the clock stands still is a paused
            # simulation, as a lockstep plant waiting for ~/start: no fault)
            return 'clock_stopped', (
                'the sample clock does not tick: no timer tick for more than odom_timeout '
                f'{timeout:g} s on the steady clock while odometry comes with newer stamps '
                '(use_sim_time without /clock?)')
        if (node_age > timeout or steady_age > timeout) and self.source_left:
            return 'idle', (f'idle since t = {(self.answered or 0) * SECOND:.6f} s: the odometry '
                            'source left (no publisher on odom: the end of a run)')
        if node_age > timeout or steady_age > timeout:
            clock = 'node' if node_age > timeout else 'steady'
            stopped = ('; the node clock has not moved since (use_sim_time without /clock?)'
                       if clock == 'steady' and node_ns == node_time else '')
            return 'stale_odometry', (
                f'stale odometry: none valid on the {clock} clock for more than odom_timeout '
                f'{timeout:g} s{stopped}')
        if (self.timer_mode and self.waiting_tick is not None and self.latest is not None
                and self.waiting_tick[1] - self.latest[0]
                > round(self.settings.max_prediction * 1e9)):
            # (the age is odometry_age_s, a value: a message that names it changes every look)
            return 'prediction_limit', (
                'the newest odometry is older than the tick by more than max_prediction '
                f'{self.settings.max_prediction:g} s: too old to roll forward')
        waiting = self.pending or self.waiting_tick is not None
        if waiting and self.waiting_since is not None:
            waited = (steady_ns - self.waiting_since) * SECOND
            if waited > self.settings.reference_timeout:
                t_wait = self._t_wait()
                return 'no_reference', (
                    'no reference for t_k (the value waiting_t) within reference_timeout '
                    f'{self.settings.reference_timeout:g} s: {self._held(t_wait)}')
        return None

    def _fault_values(self, node_ns: int, steady_ns: int) -> dict:
        """Return the numbers of a fault as /diagnostics values (its message stays the same)."""
        node_time, steady_time = self.last_valid
        values = {'odometry_age_s': max(node_ns - node_time, steady_ns - steady_time) * SECOND,
                  'last_answered_t': (self.answered or 0) * SECOND, 'rejected': self.rejected}
        t_wait = self._t_wait()
        if t_wait is not None:
            values['waiting_t'] = t_wait * SECOND
            if self.waiting_since is not None:
                values['waited_s'] = (steady_ns - self.waiting_since) * SECOND
        span = self.track.span()
        if span:
            values['reference_first_t'], values['reference_last_t'] = (x * SECOND for x in span)
        return values

    def _t_wait(self) -> int | None:
        """Return the oldest t_k waiting for its reference (ns), or None."""
        if self.pending:
            return min(self.pending) * self.dt_ns
        return self.waiting_tick[1] if self.waiting_tick is not None else None

    def _held(self, t_wait: int) -> str:
        span = self.track.span()
        if not span:
            return 'no reference received (is trajectory_publisher running?)'
        first, last = span
        held = 'the reference holds other times (the values reference_first_t, reference_last_t)'
        if not first <= t_wait <= last + 10 ** 9:
            held += ('; is trajectory_publisher on the same clock as the odometry '
                     '(use_sim_time)?')
        return held

    def _failsafe_stamp(self, node_ns: int, steady_ns: int) -> tuple[int, State | None]:
        """
        Return the stamp of a failsafe output, and the sample it answers (or None).

        The oldest sample waiting for an answer, which the law then never answers; with none,
        the stream's own time now, moved off the Δt grid so that a lockstep plant never takes
        it as an answer (one stamp, one force). On timer sampling the stream's clock is the
        node clock, so a simulation that stands still gets failsafes stamped where it stands,
        never ahead of it; on odometry sampling the source may keep another clock, so its
        time is the last stamp sent plus the steady time since. Before any output, the node
        clock.
        """
        if self.pending:
            k = min(self.pending)
            state, _ = self.pending.pop(k)
            return k * self.dt_ns, state
        if self.waiting_tick is not None:
            _, t_k = self.waiting_tick
            self.waiting_tick = None
            return t_k, None
        if self.last is None:
            return node_ns, None
        if self.timer_mode:
            stamp = max(node_ns, self.last[0].stamp + 1)
        else:
            stamp = self.last[0].stamp + max(1, steady_ns - self.last_steady)
        origin = self.clock.start if self.timer_mode and self.clock.start is not None else 0
        return stamp + ((stamp - origin) % self.dt_ns == 0), None

    # -- helpers ----------------------------------------------------------------------------
    def _alive(self, node_ns: int, steady_ns: int) -> None:
        self.last_valid = (node_ns, steady_ns)
        self.refused = None

    def _frame(self, frame_id: str) -> str:
        return (f'frame_id {frame_id!r} is not the world frame '
                f'{self.settings.world_frame!r}')

    def _restart_timeline(self, before: int | None, k: int) -> None:
        """Restart the recursion: the stream's time jumped (a simulator reset, a clock jump)."""
        old = before if before is not None else round(self.answered / self.dt_ns)
        self.monitor.restart()
        self.monitor.last_k = None
        self.pending.clear()
        self.waiting_since = None
        self.in_failsafe = self.suspect = False
        if k < old:
            self.engaged = False
            self.last = self.answered = None
            self.sent.clear()
        self.report(WARN, 'time_jump', f'time jumped {"back" if k < old else "forward"} from '
                    f'{old * self.settings.dt:.6f} s to {k * self.settings.dt:.6f} s (a '
                    'simulator reset or a clock jump): the recursion restarts here',
                    {'t': k * self.settings.dt}, event=True)

    def _check_demand(self, points: dict) -> None:
        """WARN while the reference asks for more thrust than the limit lets the law give."""
        limit = float(self.law.limits.max_thrust)
        if not limit or not points:
            return
        times = sorted(points)
        thrust = feedforward_thrust(self.law.model, [points[t].acceleration for t in times])
        worst = int(thrust.argmax())
        if thrust[worst] > limit:
            self.demanding = (times[-1], f'the reference demands up to {thrust[worst]:.1f} N '
                                         f'(m‖a_d − g‖ at t = {times[worst] * SECOND:.3f} s), '
                                         f'above the thrust limit {limit:.1f} N: it cannot be '
                                         'followed')
