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
Closed-loop runs of a law on the LGVI plant, offline (no ROS): one vehicle or N at once.

:func:`simulate` is the one loop: the state is an array of shape (3,) for one vehicle or
(N, 3) for N, and the law, the plant and the metrics are the same functions either way, so
vehicle i of a batch is the one-vehicle run of its initial state and gains by construction.
:func:`run_scenario` is the one way from the three nodes' settings to a :class:`Run`, for
``dftc_sim --offline``, the p-sweep, and the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.laws import law_from
from dftc_ros.core.model import norm, State, STATE_LIMIT
from dftc_ros.core.plant import LGVIPlant, plant_from
from dftc_ros.core.settings import steps_for
from dftc_ros.core.trajectory import Trajectory, trajectory_from
import numpy as np

#: ‖b̃‖ below this (m) counts as settled (the settling time of summary.json).
SETTLING_TOLERANCE = 1e-6

#: The columns of run.csv, in order (SI units, world frame; V is the scheme's 𝒱_k).
CSV_COLUMNS = ('t', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'xd', 'yd', 'zd', 'fx', 'fy', 'fz', 'V',
               'ex', 'ey', 'ez', 'evx', 'evy', 'evz', 'thrust', 'V_position')

#: The signals a recorded run holds, each with the time axis first: (T, ...) or (T, ..., 3).
SERIES = ('t', 'position', 'velocity', 'desired', 'force', 'position_error', 'velocity_error',
          'lyapunov', 'position_lyapunov', 'saturated')


class Metrics:
    """
    Figures of merit accumulated sample by sample, per vehicle (arrays of shape (...)).

    ΔV_max of eq. (35) (the largest positive, finite 𝒱_k - 𝒱_{k-1} of consecutive samples;
    0 if 𝒱 never rises), the settling time (first t_k after which ‖b̃_j‖ ≤ ``tolerance``
    for every later j; NaN if never), the last ‖b̃‖ and the peak ‖F‖. Vehicles that are not
    ``alive`` at a sample are left out of it.
    """

    def __init__(self, shape=(), tolerance: float = SETTLING_TOLERANCE):
        self.tolerance = tolerance
        self.dv_max = np.zeros(shape)
        self.samples = np.zeros(shape, dtype=np.int64)
        self.final_position_error = np.full(shape, np.nan)
        self.max_thrust = np.full(shape, np.nan)
        self.settling_time = np.full(shape, np.nan)   # t after the last sample outside
        self.last_t = np.full(shape, np.nan)
        self._previous = None

    def add(self, t: float, t_next: float, lyapunov, position_error, force, alive=True):
        """Take sample k at t_k = ``t``; ``t_next`` = t_{k+1} is where settling would start."""
        error, thrust = norm(position_error), norm(force)
        everyone = bool(np.all(alive))
        if not everyone:       # leave the others out: as if their values were NaN
            lyapunov = np.where(alive, lyapunov, np.nan)
            error, thrust = np.where(alive, error, np.nan), np.where(alive, thrust, np.nan)
        if self._previous is not None:
            rise = lyapunov - self._previous                    # NaN for the lost: no rise
            self.dv_max = np.where((rise > self.dv_max) & (rise < np.inf), rise, self.dv_max)
        self._previous = lyapunov
        if not np.any(self.samples):                            # the first sample
            self.settling_time = np.where(alive, t, self.settling_time)
        self.settling_time = np.where(error > self.tolerance, t_next, self.settling_time)
        self.max_thrust = np.fmax(self.max_thrust, thrust)      # fmax: NaN loses
        if everyone:
            self.final_position_error = error
            self.last_t = np.full(self.samples.shape, t)
            self.samples = self.samples + 1
        else:
            self.final_position_error = np.where(alive, error, self.final_position_error)
            self.last_t = np.where(alive, t, self.last_t)
            self.samples = self.samples + alive

    def settling(self) -> np.ndarray:
        """Return the settling time, NaN where the error was still outside at the last sample."""
        return np.where(self.settling_time > self.last_t, np.nan, self.settling_time)


def metrics_of(t, lyapunov, position_error, force,
               tolerance: float = SETTLING_TOLERANCE) -> tuple[Metrics, np.ndarray]:
    """:class:`Metrics` of recorded series (time axis first), as the loop accumulates them."""
    t = np.asarray(t, dtype=float)
    metrics = Metrics(np.shape(lyapunov)[1:], tolerance)
    for k in range(t.size):
        t_next = t[k + 1] if k + 1 < t.size else np.inf
        metrics.add(t[k], t_next, lyapunov[k], position_error[k], force[k])
    return metrics, metrics.settling()


@dataclass(eq=False)
class Run:
    """
    One run of one vehicle or N: its figures of merit and, if recorded, its signals.

    Attributes
    ----------
    scheme : str
        ``discrete`` or ``continuous``.
    dt, t_final : float
        Δt and the run length, s.
    metrics : Metrics
        Per vehicle: dv_max, settling time (``settling_time``), final ‖b̃‖, peak ‖F‖, samples.
    settling_time : numpy.ndarray
        s, NaN where it never settled.
    diverged : numpy.ndarray of bool
        Stopped early: a non-finite force, or a state beyond ``STATE_LIMIT``.
    reason : str
        What stopped the first vehicle that diverged; '' if none did.
    series : dict
        The signals of ``SERIES`` with the time axis first (samples 0 ... N; a one-vehicle
        run that diverged stops at its last valid sample, a batch holds NaN after it);
        empty unless recorded.

    """

    scheme: str
    dt: float
    t_final: float
    metrics: Metrics
    settling_time: np.ndarray
    diverged: np.ndarray
    reason: str = ''
    series: dict = field(default_factory=dict)

    def __getattr__(self, name):
        series = self.__dict__.get('series', {})
        if name in series:
            return series[name]
        raise AttributeError(name)

    def summary(self, i=()) -> dict:
        """Return vehicle ``i``'s Table I keys (the only one of a one-vehicle run), JSON-ready."""
        m = self.metrics

        def number(array):
            value = float(np.asarray(array)[i])
            return None if np.isnan(value) else value
        return {
            'scheme': self.scheme,
            'dt': self.dt,
            't_final': self.t_final,
            'dV_max': float(np.asarray(m.dv_max)[i]),
            'final_position_error': number(m.final_position_error),
            'max_thrust': number(m.max_thrust),
            'settling_time': number(self.settling_time),
            'settling_tolerance': m.tolerance,
            'samples': int(np.asarray(m.samples)[i]),
            'diverged': bool(np.asarray(self.diverged)[i]),
            'reason': self.reason,
        }

    def table(self) -> np.ndarray:
        """Return the rows of run.csv (one-vehicle run), columns ordered as ``CSV_COLUMNS``."""
        s = self.series
        return np.column_stack([
            s['t'], s['position'], s['velocity'], s['desired'], s['force'], s['lyapunov'],
            s['position_error'], s['velocity_error'], norm(s['force']),
            s['position_lyapunov']])


def simulate(law, plant: LGVIPlant, trajectory: Trajectory, initial: State, t_final: float,
             record: bool = True, tolerance: float = SETTLING_TOLERANCE) -> Run:
    """
    Run ``law`` in closed loop on ``plant`` from ``initial`` for N = round(t_final/Δt) steps.

    The force is computed at every sample k = 0 ... N (the last one for the certificate) and
    applied for k < N. A vehicle whose force is not finite, or whose state leaves
    ``STATE_LIMIT``, stops there and is marked diverged (samples 0 ... k-1 are kept); the
    others go on. ``initial`` holds one vehicle (3,) or N (N, 3); the law's gains and the
    plant's mass may hold one value per vehicle.
    """
    dt = plant.model.dt
    n = steps_for(t_final, dt)
    b, v = initial.position, initial.velocity
    shape = b.shape[:-1]
    metrics = Metrics(shape, tolerance)
    alive = np.ones(shape, dtype=bool)
    diverged, reason = np.zeros(shape, dtype=bool), ''
    series = {name: [] for name in SERIES} if record else None
    for k in range(n + 1):
        t = k * dt
        preview = trajectory.preview(k, dt, law.preview_points)
        out = law.step(b, v, preview)
        # the quick proof that every vehicle is still flying: finite sums and extremes
        flying = (np.isfinite(out.force.sum()) and np.abs(b).max() <= STATE_LIMIT
                  and np.abs(v).max() <= STATE_LIMIT)
        lost = False if flying else alive & ~(
            np.isfinite(out.force).all(-1) & (np.abs(b) <= STATE_LIMIT).all(-1)
            & (np.abs(v) <= STATE_LIMIT).all(-1))
        if np.any(lost):
            if not reason:
                i = tuple(int(j) for j in np.argwhere(lost)[0]) if shape else ()
                reason = (f'k = {k}: vehicle {i} ' if shape else f'k = {k}: ') + (
                    f'left the envelope (position {b[i].tolist()}, velocity {v[i].tolist()}, '
                    f'force {out.force[i].tolist()})')
            alive &= ~lost
            diverged |= lost
            if not alive.any():
                break
        metrics.add(t, (k + 1) * dt if k < n else np.inf, out.lyapunov, out.position_error,
                    out.force, alive)
        if record:
            _record(series, alive, t, b, v, preview[0].position, out)
        if k == n:
            break
        if diverged.any():      # the lost keep still at 0, out of the others' way
            force = np.where(alive[..., None], out.force, 0.0)
            b, v = plant.advance(b, v, force, t)
            b, v = np.where(alive[..., None], b, 0.0), np.where(alive[..., None], v, 0.0)
        else:
            b, v = plant.advance(b, v, out.force, t)
    settle = metrics.settling()
    recorded = {}
    if record:
        recorded = {name: np.array(values) for name, values in series.items()}
    return Run(law.scheme, dt, t_final, metrics, settle, diverged, reason, recorded)


def _record(series: dict, alive, t, b, v, desired, out) -> None:
    def masked(x):
        return np.where(alive[..., None] if x.ndim > alive.ndim else alive, x, np.nan)
    for name, value in (('t', t), ('position', masked(b)), ('velocity', masked(v)),
                        ('desired', desired), ('force', masked(out.force)),
                        ('position_error', masked(out.position_error)),
                        ('velocity_error', masked(out.velocity_error)),
                        ('lyapunov', masked(out.lyapunov)),
                        ('position_lyapunov', masked(out.position_lyapunov)),
                        ('saturated', out.saturated & alive)):
        series[name].append(value)


@dataclass(frozen=True, eq=False)
class Scenario:
    """The settings of the three nodes for one run, checked to fit together."""

    plant: object
    controller: object
    trajectory: object

    def __post_init__(self):
        dts = {self.plant.node: self.plant.dt, 'fts_controller': self.controller.dt,
               'trajectory_publisher': self.trajectory.dt}
        if len(set(dts.values())) > 1:
            raise InvalidParameterError(
                'the nodes disagree on dt: ' + ', '.join(f'{n} {v:g} s' for n, v in dts.items()))
        if self.plant.t_final and steps_for(self.plant.t_final, self.plant.dt) < 1:
            raise InvalidParameterError(f't_final = {self.plant.t_final:g} s is less than one '
                                        f'step of dt = {self.plant.dt:g} s')
        for name in ('initial_position',):
            if max(abs(x) for x in getattr(self.plant, name)) > self.controller.position_limit:
                raise InvalidParameterError(
                    f"{name} {list(getattr(self.plant, name))} is beyond the controller's "
                    f'position_limit = {self.controller.position_limit:g} m: it would refuse '
                    'every sample')


def run_scenario(scenario: Scenario, record: bool = True) -> Run:
    """One closed-loop run of a scenario with the core only, to the plant's ``t_final``."""
    plant, initial = plant_from(scenario.plant)
    return simulate(law_from(scenario.controller), plant, trajectory_from(scenario.trajectory),
                    initial, scenario.plant.t_final, record)
