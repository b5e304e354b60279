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
Flights of the controller loop through a stream model: latency, jitter, losses, late ticks.

:func:`fly_stream` flies ``core.controller.ControllerLoop`` (the node's decisions, failsafe
and status included), or another loop with its inputs (``sim.quadrotor``'s comparison
controllers), against a plant model in real time on one simulated clock: the LGVI
point mass of ``core.plant``, or any :class:`PlantModel` (rotorpy's quadrotor:
``sim.quadrotor.QuadrotorPlant``). The plant steps at Δt holding the newest command
(zero-order hold, as ``lgvi_plant`` in realtime), its
odometry of t_k reaches the loop ``delay`` later (unless lost), the reference window of the
trajectory publisher comes with each sample, the watchdog looks as the node's does, and in
timer sampling the ticks come at t_k plus the controller's own lateness. Deterministic: one
seed, one flight.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import heapq

from dftc_ros.core.controller import ControllerLoop
from dftc_ros.core.errors import InvalidStateError
from dftc_ros.core.laws import law_from
from dftc_ros.core.model import norm, State, STATE_LIMIT
from dftc_ros.core.monitor import ERROR
from dftc_ros.core.plant import plant_from
from dftc_ros.core.settings import ControllerSettings, steps_for
from dftc_ros.core.simulate import metrics_of, Run
from dftc_ros.core.trajectory import Trajectory, trajectory_from
import numpy as np

WINDOW = 50  # points of each reference window, as trajectory_publisher's preview_points


class PlantModel:
    """
    What :func:`fly_stream` flies: ``state`` (the vehicle now) and ``hold``.

    ``hold(force, t, duration)`` holds the world-frame force F (N; m v' = m g + F) from t for
    ``duration`` s; it raises ``InvalidStateError`` if the vehicle is lost. ``idle_force``
    is held before the controller's first command (N).
    """

    state: State
    idle_force = np.zeros(3)

    def hold(self, force: np.ndarray, t: float, duration: float) -> None:  # pragma: no cover
        raise NotImplementedError


class PointMass(PlantModel):
    """The LGVI plant of ``PlantSettings`` (eq. 4) as a :class:`PlantModel`, one step a hold."""

    def __init__(self, settings):
        self.plant, self.state = plant_from(settings)

    def hold(self, force, t, duration):
        b, v = self.plant.advance(self.state.position, self.state.velocity, force, t)
        if np.abs(b).max() >= STATE_LIMIT:
            raise InvalidStateError(f't = {t:.3f} s: the position left the envelope')
        self.state = State(b, v)


@dataclass(frozen=True)
class Stream:
    """
    What happens to the odometry on its way to the controller (all times in s).

    Attributes
    ----------
    latency : float
        Constant age of each odometry sample on arrival.
    jitter : float
        A further delay drawn uniformly from [0, jitter] per sample (order kept).
    lost : tuple of (float, float)
        Windows [start, end) of t_k whose odometry never arrives.
    late : tuple of (float, float, float)
        Bursts (start, end, delay): odometry of t_k in [start, end) arrives ``delay`` late.
    tick_delay : float
        Timer sampling: each tick comes this late (a starved controller).
    seed : int
        Seed of the jitter.

    """

    latency: float = 0.0
    jitter: float = 0.0
    lost: tuple = ()
    late: tuple = ()
    tick_delay: float = 0.0
    seed: int = 0

    def delays(self, times: np.ndarray) -> np.ndarray:
        """Delay of each sample t_k, s (inf: lost), in arrival order never overtaking."""
        rng = np.random.default_rng(self.seed)
        delay = self.latency + rng.uniform(0.0, self.jitter, times.size)
        for start, end, extra in self.late:
            delay = np.where((times >= start) & (times < end), np.maximum(delay, extra), delay)
        for start, end in self.lost:
            delay = np.where((times >= start) & (times < end), np.inf, delay)
        arrival = np.maximum.accumulate(np.where(np.isinf(delay), -np.inf, times + delay))
        return np.where(np.isinf(delay), np.inf, arrival - times)


@dataclass(eq=False)
class StreamFlight:
    """Signals of a stream flight, one row per plant step (SI units, world frame)."""

    t: np.ndarray
    position: np.ndarray
    desired: np.ndarray
    force: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    statuses: list = field(default_factory=list)   # (t, level, code) on each change
    commands: list = field(default_factory=list)   # (t received, kind, stamp)
    answers: list = field(default_factory=list)    # (t_k, level, code) of each law answer
    outputs: list = field(default_factory=list)    # (k, Command) of each law answer
    diverged: bool = False
    reason: str = ''

    @property
    def position_error(self) -> np.ndarray:
        return norm(self.position - self.desired)

    def rms_error(self, after: float = 0.0) -> float:
        """RMS of ‖b - b_d‖ over the steps at t ≥ ``after``, m."""
        e = self.position_error[self.t >= after]
        return float(np.sqrt(np.mean(e * e)))

    def run(self, scheme: str, dt: float, t_final: float) -> Run:
        """
        Return the law's answers as a :class:`Run` (as ``dftc_sim`` reads it from a bag).

        One row per answer t_k: the vehicle's true state at t_k, the reference, the law's F_k
        and certificate (with latency, the law answered its prediction of that state).
        """
        ks = np.array([k for k, _ in self.outputs], dtype=int)
        commands = [command for _, command in self.outputs]
        outputs = [command.output for command in commands]
        rows = np.minimum(ks, len(self.t) - 1)
        series = {'t': ks * dt, 'position': self.position[rows].reshape(-1, 3),
                  'velocity': self.velocity[rows].reshape(-1, 3),
                  'desired': self.desired[rows].reshape(-1, 3),
                  'force': np.array([c.force for c in commands]).reshape(-1, 3),
                  'velocity_error': np.array([o.velocity_error for o in outputs]).reshape(-1, 3),
                  'lyapunov': np.array([float(o.lyapunov) for o in outputs]),
                  'position_lyapunov': np.array([float(o.position_lyapunov) for o in outputs]),
                  'saturated': np.array([bool(o.saturated) for o in outputs])}
        series['position_error'] = series['position'] - series['desired']
        metrics, settling = metrics_of(series['t'], series['lyapunov'],
                                       series['position_error'], series['force'])
        return Run(scheme, dt, t_final, metrics, settling, np.array(self.diverged), self.reason,
                   series)


def fly_stream(controller, plant, trajectory, stream: Stream = Stream(),
               t_final: float | None = None, first_tick: int = 0,
               stop_at_error: bool = False) -> StreamFlight:
    """
    Fly ``ControllerLoop`` on ``plant`` through ``stream`` for ``t_final`` s.

    Parameters
    ----------
    controller : ControllerSettings or a loop
        The settings of the controller loop flown, or a loop already made: a
        ``ControllerLoop``, or any object with its inputs (``odometry``, ``reference``,
        ``tick``, ``watch``), ``settings``, ``dt_ns``, ``timer_mode``, ``watch_period`` and
        ``status`` (``sim.quadrotor``'s comparison controllers).
    trajectory : TrajectorySettings or Trajectory
        The reference (one Δt with the controller).
    plant : PlantSettings or PlantModel
        The LGVI plant's settings (:class:`PointMass`), or a plant model.
    stream : Stream
        The odometry's latency, jitter, losses and the ticks' lateness.
    t_final : float, optional
        s; the plant settings' ``t_final`` if not given.
    first_tick : int
        Timer sampling: the first tick k (a timer under /clock ticks first at t_1, as beside
        ``rotorpy_plant`` in lockstep); the plant holds ``idle_force`` until an answer.
    stop_at_error : bool
        End the flight, ``diverged``, at the loop's first ERROR status or failsafe output:
        the controller gave up on the vehicle (the comparison study's rule).

    A plant that raises ``InvalidStateError`` ends the flight there: ``diverged``, with the
    reason.

    """
    loop = (ControllerLoop(controller, law_from(controller))
            if isinstance(controller, ControllerSettings) else controller)
    model = plant if isinstance(plant, PlantModel) else PointMass(plant)
    if not isinstance(trajectory, Trajectory):
        trajectory = trajectory_from(trajectory)
    dt, dt_ns, frame = loop.settings.dt, loop.dt_ns, loop.settings.world_frame
    n = steps_for(t_final or plant.t_final, dt)
    times = np.arange(n + 1) * dt
    delays = stream.delays(times)
    events = []                       # (time ns, order, kind, k)
    for k in range(n + 1):
        heapq.heappush(events, (k * dt_ns, 0, 'step', k))
        if np.isfinite(delays[k]):
            heapq.heappush(events, (k * dt_ns + round(delays[k] * 1e9), 2, 'odometry', k))
        if loop.timer_mode and k >= first_tick:
            heapq.heappush(events, (k * dt_ns + round(stream.tick_delay * 1e9), 3, 'tick', k))
    heapq.heappush(events, (loop.watch_period(), 4, 'watch', 0))
    odometry, force = {}, model.idle_force
    rows, flight = [], StreamFlight(*(np.empty(0),) * 4)
    while events:
        now, _, kind, k = heapq.heappop(events)
        commands = []
        if kind == 'step':
            if k > 0:
                try:
                    model.hold(force, times[k - 1], dt)
                except InvalidStateError as exc:
                    flight.diverged, flight.reason = True, str(exc)
                    break
            state = model.state
            odometry[k] = state
            rows.append((times[k], state.position, trajectory.sample(times[k]).position, force,
                         state.velocity))
            window = {(k + i) * dt_ns: trajectory.sample((k + i) * dt) for i in range(WINDOW)}
            commands = loop.reference(frame, window, now, now)
        elif kind == 'odometry':
            commands = loop.odometry(k * dt_ns, frame, odometry.pop(k), now, now)
        elif kind == 'tick':
            commands = loop.tick(now, now)
        elif now <= n * dt_ns:
            commands = loop.watch(now, now)
            heapq.heappush(events, (now + loop.watch_period(), 4, 'watch', 0))
        for command in commands:
            force = command.force
            flight.commands.append((now * 1e-9, command.kind, command.stamp))
            if command.kind == 'law':
                flight.answers.append((command.stamp * 1e-9, loop.status.level, loop.status.code))
                flight.outputs.append((round(command.stamp / dt_ns), command))
        status = loop.status
        if not flight.statuses or flight.statuses[-1][1:] != (status.level, status.code):
            flight.statuses.append((now * 1e-9, status.level, status.code))
        if stop_at_error and (status.level == ERROR
                              or any(c.kind == 'failsafe' for c in commands)):
            flight.diverged = True
            flight.reason = f't = {now * 1e-9:.3f} s: the controller gave up: {status.message}'
            break
    flight.t = np.array([r[0] for r in rows])
    flight.position, flight.desired, flight.force, flight.velocity = (
        np.array([r[i] for r in rows]) for i in (1, 2, 3, 4))
    return flight
