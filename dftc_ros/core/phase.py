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
The phases of a plant's run, one machine for both plants: when to publish, step, give up.

A run goes: waiting for ~/start (``autostart: false``), waiting for a controller (realtime
with ``wait_for_controller``: nothing steps before a command answers the initial state),
running, finished (holding the last state, deaf to commands, until ``~/reset``). The node
feeds :class:`PlantRun` the steady clock's readings (ns) and the commands it decodes, and does
what each call returns (flags: publish the current sample, with /clock, step, fail), so the
decisions can be tested on fake clocks. The physics stays in the node's plant.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass
from typing import Callable, NamedTuple

from dftc_ros.core.monitor import ERROR, OK, WARN
from dftc_ros.core.settings import RotorpyPlantSettings, steps_for
from dftc_ros.core.timing import dt_nanoseconds, NANOSECONDS, sample_index, sample_stamp
import numpy as np

WAITING_FOR_START = 'waiting for ~/start'
WAITING_FOR_CONTROLLER = 'waiting for a controller'
RUNNING = 'running'
FINISHED = 'finished'

HEARTBEAT_PERIOD = 0.05  # s, steady clock: the node's timer; the initial state while waiting
RESEND_PERIOD = 0.25     # s, steady clock: lockstep re-sends the sample it waits at
MAX_CATCH_UP = 0.1       # s: off the grid, realtime integrates at most this much per tick
BEHIND_HOLD = 1.0        # s, steady: the ERROR of a skip holds this long after the last one
#: A realtime run that skips ahead HALT_SKIPS times or more within HALT_WINDOW s of wall
#: time, HALT_SKIPPED s in all, halts: the vehicle held where it was, ERROR, until ~/reset.
#: A stall of the machine (one skip, however long) is flown through, and so is a plant that
#: now and then falls 0.1 s behind; a load it cannot keep up with (a skip every tick) is not:
#: beside two busy processes on two cores the vehicle was a metre off within the 3 s that a
#: windowed real-time factor took to fall below 0.75, and lost 30 m off later; halted at
#: the fifth skip it is held within millimetres (test_ros_load.py; centimetres before each
#: step took the commands queued since the last, ``SelfEnding.on_step``).
HALT_WINDOW, HALT_SKIPS, HALT_SKIPPED = 3.0, 5, 0.5

#: What a call asks the node to do, combined with ``|``.
PUBLISH = 1   # publish the current sample: odometry at ``t_ns``
CLOCK = 2     # and /clock = ``t_ns`` with it
STEP = 4      # fly ``command`` from ``t_ns`` to ``target_ns``, then call ``stepped``
FAIL = 8      # stop with ``failure`` as the error
LATE = 16     # fell behind the steady clock: skipped ``skipped_ns`` ahead

_STATUS = {
    WAITING_FOR_START: (OK, 'waiting for ~/start: publishing the initial state at t = 0 s'),
    WAITING_FOR_CONTROLLER: (OK, 'waiting for a controller: publishing the initial state at '
                                 't = 0 s without stepping until a command answers it'),
    RUNNING: (OK, RUNNING),
    FINISHED: (OK, 'finished: holding the last state (~/reset runs again)'),
}


class Reply(NamedTuple):
    """The answer to ~/start or ~/reset, and what the node does next (flags)."""

    success: bool
    message: str
    action: int = 0


@dataclass(frozen=True)
class RunSettings:
    """What a plant's phases depend on; times in integer ns, ``force_timeout`` in s."""

    lockstep: bool                   # step on the command stamped as the current sample
    autostart: bool = True           # as the plants' parameters of these names
    wait_for_controller: bool = True
    force_timeout: float = 5.0       # s, steady: lockstep gives up; realtime goes stale
    dt_ns: int = 10_000_000          # Δt: the grid of the samples
    step_ns: int = 10_000_000        # off the grid, realtime flies whole multiples of it
    end_ns: int | None = None        # t_final; None runs until stopped
    # on the grid (the LGVI plant, rotorpy in lockstep) a command answers the sample it is
    # stamped with; off it (rotorpy in realtime, stamped on the node clock) any command does
    on_grid: bool = True
    first_answered: int = 0          # 1: rotorpy flies [0, t_1) at zero (no tick at t_0)
    hold_stale: bool = False         # realtime: keep a stale command (else zero)
    clock_decimation: int = 1        # /clock with every n-th step (and every sample re-sent)
    clock: bool = True               # whether the plant publishes /clock at all
    command: str = 'force_setpoint'  # for messages: the commands' topic,
    stale: str = 'stale_force = zero'  # the stale policy,
    hint: str = ''                   # what to check when publishers do not answer
    dropout: tuple = ()              # (start, end) ns: no odometry for t_k in [start, end)

    @classmethod
    def of(cls, settings) -> RunSettings:
        """Return the run settings of a ``PlantSettings`` or a ``RotorpyPlantSettings``."""
        lockstep, dt_ns = settings.mode == 'lockstep', dt_nanoseconds(settings.dt)
        end = (sample_stamp(steps_for(settings.t_final, settings.dt), dt_ns)
               if settings.t_final > 0 else None)
        common = {'lockstep': lockstep, 'autostart': settings.autostart,
                  'wait_for_controller': settings.wait_for_controller,
                  'force_timeout': settings.force_timeout, 'dt_ns': dt_ns}
        if not isinstance(settings, RotorpyPlantSettings):
            start, length = settings.odom_dropout_start, settings.odom_dropout_duration
            return cls(**common, step_ns=dt_ns, end_ns=end, hold_stale=settings.stale_force ==
                       'hold', clock_decimation=settings.clock_decimation,
                       dropout=(round(start * NANOSECONDS), round((start + length)
                                                                  * NANOSECONDS))
                       if length > 0 else (),
                       stale=f'stale_force = {settings.stale_force}',
                       hint='a controller answers only odometry it has a reference for (its '
                            '/diagnostics says what it waits for)')
        if not lockstep and settings.t_final > 0:
            end = round(settings.t_final * NANOSECONDS)
        return cls(**common, step_ns=dt_nanoseconds(settings.step), end_ns=end,
                   on_grid=lockstep, first_answered=1, clock=lockstep,
                   hold_stale=settings.stale_command == 'hold',
                   command=f'{settings.command}_setpoint',
                   stale=f'stale_command = {settings.stale_command}',
                   hint='is fts_controller on sampling:=timer with use_sim_time, and the same '
                        'dt?')


_ZERO = np.zeros(3)


def dropped_samples(settings: RunSettings, last: int) -> range:
    """Return the samples k = 0 ... ``last`` whose odometry the dropout of ``settings`` drops."""
    if not settings.dropout:
        return range(0)
    start, end = (-(-t // settings.dt_ns) for t in settings.dropout)   # the first k·Δt ≥ t
    return range(min(start, last + 1), min(end, last + 1))


class PlantRun:
    """
    The phase machine of a plant's run; every method takes the steady clock's ``now_ns``.

    The node reads ``phase``, ``k`` and ``t_ns`` (the current sample and its time; off the
    grid k stays 0), ``command`` and ``target_ns`` (what STEP flies, in the plant's unit: N or
    m/s², and to when), ``failure`` (after FAIL) and ``status``.
    """

    def __init__(self, settings: RunSettings):
        self.settings = settings
        self.phase = FINISHED
        self.failure = None

    # -- the phases -------------------------------------------------------------------------
    def begin(self, now_ns: int) -> int:
        """Start a run at t = 0 (at start-up and by ``reset``); return what to do."""
        self.k, self.t_ns, self.target_ns, self.skipped_ns = 0, 0, 0, 0
        self.behind_ns = None      # steady ns of the last skip ahead (realtime off the grid)
        self.skipped_total_ns = 0
        self.skips = collections.deque()   # (steady ns, ns skipped) of the last HALT_WINDOW
        self.halted = None         # the real-time factor that halted the run, or None
        self.command, self.stale, self.origin_ns = _ZERO, False, None
        self.waiting_ns = self.sent_ns = self.command_ns = now_ns
        self.publishers = 0
        if not self.settings.autostart:
            self.phase = WAITING_FOR_START
            return self._out(PUBLISH | CLOCK)
        return self._go(now_ns)

    def start(self, now_ns: int) -> Reply:
        """~/start: leave WAITING_FOR_START (for a controller, or running)."""
        if self.phase == FINISHED:
            return Reply(False, f'finished at t = {self.t:.6f} s: call ~/reset to run again'
                         + ('' if self.settings.autostart else ', then ~/start'))
        if self.phase != WAITING_FOR_START:
            return Reply(False, f'already started ({self.phase})')
        action = self._go(now_ns)
        return Reply(True, f'started; now {self.phase}', action)

    def reset(self, now_ns: int) -> Reply:
        """~/reset: the run again from t = 0, as at start-up (the node resets its plant)."""
        was = f'{self.phase} at t = {self.t:.6f} s'
        action = self.begin(now_ns)
        return Reply(True, f'reset to t = 0 s from {was}; now {self.phase}', action)

    def _go(self, now_ns: int) -> int:
        if not self.settings.lockstep and self.settings.wait_for_controller:
            self.phase = WAITING_FOR_CONTROLLER
            return self._out(PUBLISH | CLOCK)
        return self._run(now_ns)

    def _run(self, now_ns: int) -> int:
        self.phase = RUNNING
        self.waiting_ns = self.sent_ns = self.command_ns = self.origin_ns = now_ns
        if self.settings.lockstep and self.k < self.settings.first_answered:
            self.command, self.target_ns = _ZERO, sample_stamp(self.k + 1, self.settings.dt_ns)
            return self._out(PUBLISH | CLOCK | STEP)
        return self._out(PUBLISH | CLOCK)

    # -- inputs -----------------------------------------------------------------------------
    @property
    def listening(self) -> bool:
        """Whether commands matter now: a finished run takes none, and says nothing of them."""
        return self.phase != FINISHED

    def take(self, stamp_ns: int, command, now_ns: int) -> int:
        """
        Take a command stamped ``stamp_ns``; return what to do.

        Lockstep steps on the one that answers the current sample; realtime holds the
        latest, and a first answer ends WAITING_FOR_CONTROLLER. On the grid a stamp off it
        raises :class:`~dftc_ros.core.errors.PreviewError` (the command is ignored).
        """
        if not self.listening:
            return 0
        s = self.settings
        answers = (not s.on_grid or stamp_ns == self.t_ns
                   or sample_stamp(sample_index(stamp_ns, s.dt_ns), s.dt_ns) == self.t_ns)
        if s.lockstep:
            if self.phase != RUNNING or not answers:
                return 0  # a duplicate, late or early answer: not the one the plant waits for
            self.command, self.target_ns = command, sample_stamp(self.k + 1, s.dt_ns)
            return STEP
        self.command, self.command_ns, self.stale = command, now_ns, False
        if self.phase == WAITING_FOR_CONTROLLER and answers:
            return self._run(now_ns)
        return 0

    def stepped(self, now_ns: int) -> int:
        """Count the step to ``target_ns`` done; return what to do (finish after the last)."""
        s = self.settings
        self.t_ns = self.target_ns
        if s.on_grid:
            self.k += 1
        self.waiting_ns = self.sent_ns = now_ns
        last = s.end_ns is not None and self.t_ns >= s.end_ns
        if last:
            self.phase = FINISHED
        return self._out(PUBLISH | (CLOCK if last or self.k % s.clock_decimation == 0 else 0))

    # -- timers -----------------------------------------------------------------------------
    def on_timer(self, now_ns: int, publishers: Callable[[], int]) -> int:
        """
        Every HEARTBEAT_PERIOD: the initial state while waiting; lockstep's re-send.

        ``publishers()`` counts the publishers of the commands; a change restarts the count
        to ``force_timeout`` (a controller that came is given the whole of it).
        """
        if self.phase in (WAITING_FOR_START, WAITING_FOR_CONTROLLER):
            return self._out(PUBLISH | CLOCK)
        s = self.settings
        if (self.phase != RUNNING or not s.lockstep
                or now_ns - self.sent_ns < RESEND_PERIOD * NANOSECONDS):
            return 0
        self.sent_ns = now_ns
        count = publishers()
        if count != self.publishers:
            self.publishers, self.waiting_ns = count, now_ns
        if now_ns - self.waiting_ns > s.force_timeout * NANOSECONDS:
            why = (f'no node publishes {s.command} here (is fts_controller running, in this '
                   'namespace and ROS_DOMAIN_ID?)' if count == 0 else
                   f'{count} publisher(s) of {s.command}, none answered: {s.hint}')
            self.failure = (f'no {s.command} for t = {self.t:.6f} s (step {self.k}) within '
                            f'force_timeout = {s.force_timeout} s: {why}; stopping')
            return FAIL
        return self._out(PUBLISH | CLOCK)

    def tick(self, now_ns: int) -> int:
        """Realtime, on the node's step timer: step with the command held, or stale's."""
        s = self.settings
        if self.phase != RUNNING or s.lockstep:
            return 0
        if now_ns - self.command_ns > s.force_timeout * NANOSECONDS:
            self.stale = True
            if not s.hold_stale:
                self.command = _ZERO
        if s.on_grid:  # one step of Δt a tick
            self.target_ns = sample_stamp(self.k + 1, s.dt_ns)
            return STEP
        # off the grid: whole steps up to the steady clock, never more than MAX_CATCH_UP at once
        behind, action = now_ns - self.origin_ns - self.t_ns, STEP
        if behind > MAX_CATCH_UP * NANOSECONDS:
            self.skipped_ns = behind - s.step_ns
            self.origin_ns += self.skipped_ns
            self.behind_ns, self.skipped_total_ns = now_ns, self.skipped_total_ns + self.skipped_ns
            self.skips.append((now_ns, self.skipped_ns))
            behind, action = s.step_ns, STEP | LATE
            if self._cannot_keep_up(now_ns):
                self.phase, self.halted = FINISHED, self.real_time_factor
                return 0
        elif self.behind_ns is not None and now_ns - self.behind_ns > BEHIND_HOLD * NANOSECONDS:
            self.behind_ns = None  # kept up for BEHIND_HOLD: real time again
        steps = behind // s.step_ns
        if steps < 1:
            return 0
        self.target_ns = self.t_ns + steps * s.step_ns
        return action

    def _cannot_keep_up(self, now_ns: int) -> bool:
        """Whether the skips of the last HALT_WINDOW say a load, not a stall."""
        while self.skips and self.skips[0][0] <= now_ns - round(HALT_WINDOW * NANOSECONDS):
            self.skips.popleft()
        return (len(self.skips) >= HALT_SKIPS
                and sum(skipped for _, skipped in self.skips) > HALT_SKIPPED * NANOSECONDS)

    # -- outputs ----------------------------------------------------------------------------
    @property
    def real_time_factor(self) -> float:
        """
        Return the simulated time over the wall time since running (1: real time), or 1.

        A halted run: the factor when it halted.
        """
        if self.halted is not None:
            return self.halted
        if self.settings.on_grid or self.origin_ns is None or self.t_ns == 0:
            return 1.0
        return self.t_ns / (self.t_ns + self.skipped_total_ns)

    @property
    def t(self) -> float:
        """Return the current sample's time, s."""
        return self.t_ns / NANOSECONDS

    def stamp(self, t_ns: int, now_ns: int) -> int:
        """Return the stamp of ``t_ns``: itself on the grid, else steady (now_ns until running)."""
        if self.settings.on_grid:
            return t_ns
        return now_ns if self.origin_ns is None else self.origin_ns + t_ns

    @property
    def status(self) -> tuple[int, str]:
        """
        Return what /diagnostics says: (level, message), the message as stable as the state.

        The phase, OK; WARN while a stale command is applied; ERROR while a realtime run
        cannot keep real time: it skips ahead rather than integrate a step longer than
        ``step`` (the vehicle stands still in the time skipped), so its flight is not the
        physics it shows; ``real_time_factor`` says by how much.
        """
        if self.phase == FINISHED and self.halted is not None:
            return ERROR, (f'halted: the machine cannot integrate the vehicle in real time (it '
                           f'skipped ahead {HALT_SKIPS} times or more within {HALT_WINDOW:g} s; '
                           'the value real_time_factor), so its flight would not be physics: '
                           'the vehicle is held where it was; use mode lockstep, a longer '
                           'step, or a less loaded machine, then ~/reset')
        if self.phase == RUNNING and self.behind_ns is not None:
            return ERROR, ('running behind real time: the machine cannot integrate the vehicle '
                           'as fast as the wall clock, so the plant skips ahead (the vehicle '
                           'stands still in the time skipped); use mode lockstep, a longer '
                           'step, or a less loaded machine')
        if self.dropping:
            return WARN, ('running; dropping odometry: a fault injected (odom_dropout_start, '
                          'odom_dropout_duration), no odometry until the value dropout_end')
        if self.phase == RUNNING and self.stale:
            return WARN, (f'running; no {self.settings.command} for more than force_timeout: '
                          f'applying {self.settings.stale}')
        return _STATUS[self.phase]

    @property
    def dropping(self) -> bool:
        """Whether the current sample falls in the injected odometry dropout."""
        window = self.settings.dropout
        return self.phase == RUNNING and bool(window) and window[0] <= self.t_ns < window[1]

    def _out(self, action: int) -> int:
        if self.dropping:   # the sample is never published; lockstep flies on at once
            action &= ~PUBLISH
            if self.settings.lockstep:
                self.target_ns = sample_stamp(self.k + 1, self.settings.dt_ns)
                action |= STEP
        return action if self.settings.clock else action & ~CLOCK
