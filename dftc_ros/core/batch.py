"""Closed loops of N vehicles at once: the laws and the LGVI plant in numpy over the vehicle axis.

Each vehicle has its own initial state, gains (β, κ, p and a diagonal P for the discrete law
of eqs. 16, 26, 27; κ_t, p and a diagonal P_r for the sampled continuous one), mass and thrust
limit; the batch shares Δt, gravity, the trajectory, the disturbance and the run length (run
one batch per Δt to sweep it). One step is some 150 numpy operations on arrays of N, so a
Monte Carlo over 10 000 vehicles runs at millions of vehicle-steps per second
(docs/benchmarks.md).

Vehicle i of a batch is the closed loop that :func:`dftc_ros.core.simulate.simulate` runs
with the scalar law, plant and state of :func:`vehicle`, bit for bit: the arithmetic is the
scalar law's, operation for operation and in the same order, on the same floats (the
reference is sampled by the scalar trajectory once per step and shared by all vehicles).
Powers go through ``np.float_power``, whose loop calls libm's ``pow`` like CPython's ``**``;
``np.power`` has a SIMD loop (AVX-512 here) that is up to one ulp off, which the sampled
continuous law at large Δt amplifies to visible differences. test/test_batch.py holds every
sample of every signal to 1e-12 of its scale.

The metrics are accumulated on line, step by step, exactly as :meth:`Run.summary` computes
them afterwards: ΔV_max of eq. (35), the settling time, the final ‖b̃‖ and the peak ‖F‖. Full
time series are kept only on request (``record=True``), since for N = 10 000 and 1 000 steps
one vector signal alone is 240 MB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dftc_ros.core.continuous import ContinuousGains, SampledContinuousFTSLaw
from dftc_ros.core.discrete import DENOMINATOR_FLOOR, DiscreteFTSLaw, DiscreteGains
from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.params import CONTROLLER, MASS, ParamSpec
from dftc_ros.core.plant import Disturbance, LGVIPlant
from dftc_ros.core.simulate import steps_for
from dftc_ros.core.trajectory import Trajectory

# check_vector's limit: a state component beyond it ends the scalar run, and so a vehicle.
STATE_LIMIT = 1e6


def per_vehicle(name: str, values, n: int | None = None, spec: ParamSpec | None = None,
                width: int | None = None) -> np.ndarray:
    """``values`` as a float array with one entry (or row of ``width``) per vehicle.

    A scalar (or one row) is repeated for every vehicle. With ``spec``, every element must
    lie in the range of that entry of the parameter table, the same rule the scalar
    constructors apply.

    Raises
    ------
    InvalidParameterError
        If the shape does not fit ``n`` vehicles, a value is not finite, or one breaks the
        rule of ``spec``; the message names ``name`` and the first offending vehicle.
    """
    array = np.array(values, dtype=float)
    shape = () if width is None else (width,)
    if array.shape == shape:
        if n is None:
            raise InvalidParameterError(f'{name}: give one value per vehicle, or pass n')
        array = np.broadcast_to(array, (n,) + shape).copy()
    if array.ndim != 1 + len(shape) or array.shape[1:] != shape or (
            n is not None and array.shape[0] != n):
        want = f'({n if n is not None else "N"}{", " + str(width) if width else ""})'
        raise InvalidParameterError(f'{name} must have shape {want}, got {array.shape}')
    if array.shape[0] == 0:
        raise InvalidParameterError(f'{name}: a batch needs at least one vehicle')
    flat = array.reshape(array.shape[0], -1)
    bad = ~np.isfinite(flat).all(axis=1)
    if spec is not None:
        lo, hi = spec.minimum, spec.maximum
        if lo is not None:
            bad |= ((flat <= lo) if spec.open_min else (flat < lo)).any(axis=1)
        if hi is not None:
            bad |= ((flat >= hi) if spec.open_max else (flat > hi)).any(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        rule = spec.range_text() if spec is not None else 'finite'
        raise InvalidParameterError(
            f'{name}[{i}] = {array[i].tolist()} is outside {rule}')
    return array


_POSITIVE = ParamSpec('diagonal', 'double', 1.0, '1', 'diagonal gain entry', 0.0, 1e6,
                      open_min=True)


@dataclass(frozen=True, eq=False)
class DiscreteBatchGains:
    """Per-vehicle gains of the discrete law (eqs. 16, 26, 27).

    Attributes
    ----------
    P : numpy.ndarray, shape (N, 3)
        Diagonal of the SPD gain P of eq. (5), each entry > 0.
    beta, kappa : numpy.ndarray, shape (N,)
        β > 0 (eqs. 16-17) and κ > 0 (eqs. 27, 30).
    p : numpy.ndarray, shape (N,)
        Exponent, 1 < p < 2.

    Scalars (or one diagonal) are repeated for every vehicle when the count is known from
    another argument; give ``n`` to fix it.
    """

    P: np.ndarray
    beta: np.ndarray
    kappa: np.ndarray
    p: np.ndarray
    n: int | None = field(default=None, compare=False)

    scheme = 'discrete'

    def __post_init__(self):
        n = _count(self.n, self.P, (self.beta, self.kappa, self.p))
        object.__setattr__(self, 'P', per_vehicle('P', self.P, n, _POSITIVE, 3))
        for name in ('beta', 'kappa', 'p'):
            object.__setattr__(self, name,
                               per_vehicle(name, getattr(self, name), n, CONTROLLER[name]))
        object.__setattr__(self, 'n', n)

    def gains_for(self, i: int) -> DiscreteGains:
        """The scalar gains of vehicle ``i``."""
        return DiscreteGains(tuple(float(x) for x in self.P[i]), float(self.beta[i]),
                             float(self.kappa[i]), float(self.p[i]))

    def law_for(self, i: int, model: VehicleModel, max_thrust: float = 0.0) -> DiscreteFTSLaw:
        """The scalar law of vehicle ``i`` (mass, Δt and gravity from ``model``)."""
        return DiscreteFTSLaw(model, self.gains_for(i), max_thrust)


@dataclass(frozen=True, eq=False)
class ContinuousBatchGains:
    """Per-vehicle gains of the sampled continuous law (Sec. IV).

    Attributes
    ----------
    P_r : numpy.ndarray, shape (N, 3)
        Diagonal of the SPD gain P_r, each entry > 0.
    kappa_t : numpy.ndarray, shape (N,)
        κ_t > 0.
    p : numpy.ndarray, shape (N,)
        Exponent, 1 < p < 2.
    """

    P_r: np.ndarray
    kappa_t: np.ndarray
    p: np.ndarray
    n: int | None = field(default=None, compare=False)

    scheme = 'continuous'

    def __post_init__(self):
        n = _count(self.n, self.P_r, (self.kappa_t, self.p))
        object.__setattr__(self, 'P_r', per_vehicle('P_r', self.P_r, n, _POSITIVE, 3))
        for name in ('kappa_t', 'p'):
            object.__setattr__(self, name,
                               per_vehicle(name, getattr(self, name), n, CONTROLLER[name]))
        object.__setattr__(self, 'n', n)

    def gains_for(self, i: int) -> ContinuousGains:
        """The scalar gains of vehicle ``i``."""
        return ContinuousGains(tuple(float(x) for x in self.P_r[i]), float(self.kappa_t[i]),
                               float(self.p[i]))

    def law_for(self, i: int, model: VehicleModel,
                max_thrust: float = 0.0) -> SampledContinuousFTSLaw:
        """The scalar law of vehicle ``i`` (mass, Δt and gravity from ``model``)."""
        return SampledContinuousFTSLaw(model, self.gains_for(i), max_thrust)


def _count(n, matrix, scalars) -> int | None:
    """The vehicle count: ``n`` if given, else the length of the first per-vehicle value."""
    if n is not None:
        return int(n)
    m = np.asarray(matrix)
    if m.ndim == 2:
        return m.shape[0]
    for value in scalars:
        if np.ndim(value) == 1:
            return len(value)
    return None


@dataclass(eq=False)
class BatchRun:
    """The outcome of :func:`simulate_batch`, one entry per vehicle.

    Attributes
    ----------
    scheme : str
        ``discrete`` or ``continuous``.
    dt, t_final : float
        Δt and the run length, s; the run has ``steps`` = round(t_final/Δt) steps.
    dv_max : numpy.ndarray, shape (N,)
        ΔV_max of eq. (35) over the samples of the run (0 if 𝒱 never increases).
    settling_time : numpy.ndarray, shape (N,)
        First t_k after which ‖b̃_j‖ ≤ ``settling_tolerance`` for all later j, s; NaN if the
        error is still above it at the last sample.
    final_position_error : numpy.ndarray, shape (N,)
        ‖b̃‖ at the last sample, m.
    max_thrust : numpy.ndarray, shape (N,)
        Peak ‖F_k‖ over the run, N.
    diverged : numpy.ndarray of bool, shape (N,)
        The run stopped early: a non-finite force or a state beyond 1e6 (as in the scalar
        path, which raises there).
    samples : numpy.ndarray of int, shape (N,)
        Samples recorded: steps + 1, or fewer for a diverged vehicle.
    position, velocity, force, position_error : numpy.ndarray, shape (N, steps + 1, 3)
        Only with ``record=True``: b_k (m), v_k (m/s), F_k (N), b̃_k (m); NaN after a
        divergence.
    lyapunov : numpy.ndarray, shape (N, steps + 1)
        Only with ``record=True``: the law's 𝒱_k (eq. 25 for the discrete law).
    """

    scheme: str
    dt: float
    t_final: float
    steps: int
    settling_tolerance: float
    dv_max: np.ndarray
    settling_time: np.ndarray
    final_position_error: np.ndarray
    max_thrust: np.ndarray
    diverged: np.ndarray
    samples: np.ndarray
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    force: np.ndarray | None = None
    position_error: np.ndarray | None = None
    lyapunov: np.ndarray | None = None

    @property
    def vehicles(self) -> int:
        """N, the number of vehicles."""
        return int(self.dv_max.size)

    def summary(self, i: int) -> dict:
        """Vehicle ``i`` in the keys and conventions of :meth:`Run.summary` (None for NaN)."""
        settle = float(self.settling_time[i])
        return {
            'scheme': self.scheme,
            'dt': self.dt,
            't_final': self.t_final,
            'dV_max': float(self.dv_max[i]),
            'final_position_error': float(self.final_position_error[i]),
            'max_thrust': float(self.max_thrust[i]),
            'settling_time': None if math.isnan(settle) else settle,
            'settling_tolerance': self.settling_tolerance,
            'samples': int(self.samples[i]),
            'diverged': bool(self.diverged[i]),
        }


@dataclass(frozen=True, eq=False)
class BatchInitial:
    """Initial states of N vehicles: b_0 (m) and v_0 (m/s), world frame, shape (N, 3)."""

    position: np.ndarray
    velocity: np.ndarray

    def __post_init__(self):
        position = np.array(self.position, dtype=float)
        n = position.shape[0] if position.ndim == 2 else None
        if n is None and np.ndim(self.velocity) == 2:
            n = np.shape(self.velocity)[0]
        for name, value in (('position', position), ('velocity', self.velocity)):
            array = per_vehicle(f'initial {name}', value, n, width=3)
            if np.abs(array).max() > STATE_LIMIT:
                i = int(np.argmax(np.abs(array).max(axis=1)))
                raise InvalidStateError(
                    f'initial {name}[{i}] = {array[i].tolist()} exceeds the limit '
                    f'{STATE_LIMIT:g}')
            object.__setattr__(self, name, array)

    def state_for(self, i: int) -> State:
        """The scalar initial state of vehicle ``i``."""
        return State(tuple(float(x) for x in self.position[i]),
                     tuple(float(x) for x in self.velocity[i]))


def simulate_batch(gains, trajectory: Trajectory, initial: BatchInitial, t_final: float,
                   model: VehicleModel, mass=None, disturbance: Disturbance | None = None,
                   max_thrust=0.0, settling_tolerance: float = 1e-6,
                   record: bool = False) -> BatchRun:
    """Run N closed loops of one law on the LGVI plant for N = round(t_final/Δt) steps.

    Parameters
    ----------
    gains : DiscreteBatchGains or ContinuousBatchGains
        Per-vehicle gains; their type selects the law.
    trajectory : Trajectory
        b_d(t), shared; sampled once per step on the grid t_j = j·Δt.
    initial : BatchInitial
        b_0, v_0 per vehicle.
    t_final : float
        Run length, s.
    model : VehicleModel
        Δt (s) and gravity (m/s²) of the batch, and the mass unless ``mass`` is given.
    mass : float or array_like, shape (N,), optional
        Per-vehicle m, kg.
    disturbance : Disturbance, optional
        Added to every vehicle's force, N.
    max_thrust : float or array_like, shape (N,)
        Limit of ‖F‖ per vehicle, N; 0 means none.
    settling_tolerance : float
        m, for the settling time.
    record : bool
        Keep the time series (memory N·(steps+1)·13 floats).

    Returns
    -------
    BatchRun
        The metrics of every vehicle (and the time series with ``record``).

    Raises
    ------
    InvalidParameterError
        If a per-vehicle value has the wrong shape or breaks its rule.

    Notes
    -----
    As in :func:`~dftc_ros.core.simulate.simulate`, the force is computed at every sample
    k = 0 ... N (the last one only for its 𝒱_N) and applied for k < N; a vehicle whose force
    is not finite, or whose next state leaves the envelope, stops there and is marked
    diverged; its metrics cover the samples before.
    """
    if not isinstance(gains, (DiscreteBatchGains, ContinuousBatchGains)):
        raise InvalidParameterError(
            f'gains must be DiscreteBatchGains or ContinuousBatchGains, got {type(gains)!r}')
    n = initial.position.shape[0]
    if gains.n != n:
        raise InvalidParameterError(
            f'gains are for {gains.n} vehicles, initial states for {n}')
    mass = per_vehicle('mass', model.mass if mass is None else mass, n, MASS)
    limit = per_vehicle('max_thrust', max_thrust, n, CONTROLLER['max_thrust'])
    dt = model.dt
    steps = steps_for(t_final, dt)
    if settling_tolerance < 0.0 or not math.isfinite(settling_tolerance):
        raise InvalidParameterError(
            f'settling_tolerance must be a finite number >= 0 m, got {settling_tolerance!r}')
    disturbance = disturbance or Disturbance()
    loop = _Loop(gains, trajectory, initial, model, mass, limit, disturbance, steps,
                 settling_tolerance, record)
    with np.errstate(all='ignore'):
        loop.run()
    return loop.result(gains.scheme, t_final)


class _Loop:
    """A batch run in progress: b, v as one array of N per component, and the metrics.

    A vehicle that stops (diverges) keeps being stepped with the others, which is cheaper
    than taking it out; from then on its values are ignored (``alive`` is False).
    """

    def __init__(self, gains, trajectory, initial, model, mass, limit, disturbance, steps,
                 tolerance, record):
        n = initial.position.shape[0]
        self.n, self.gains, self.dt, self.steps = n, gains, model.dt, steps
        self.gravity = model.gravity
        self.mass, self.limit, self.clip = mass, limit, bool((limit > 0.0).any())
        self.disturbance, self.tolerance = disturbance, tolerance
        self.inside = largest_square_within(tolerance)
        need = 3 if gains.scheme == 'discrete' else 1
        # b^d (and v_d, a_d) at t_j = j·Δt from the scalar trajectory: the very floats the
        # scalar path's preview holds.
        points = [trajectory.sample(j * model.dt) for j in range(steps + need)]
        self.reference = [(pt.position, pt.velocity, pt.acceleration) for pt in points]
        self.b = [initial.position[:, c].copy() for c in range(3)]
        self.v = [initial.velocity[:, c].copy() for c in range(3)]
        self.alive = np.ones(n, dtype=bool)
        self.samples = np.full(n, steps + 1, dtype=np.int64)
        self.dv_max = np.zeros(n)
        self.last_outside = np.full(n, -1, dtype=np.int64)
        self.final_error_squared = np.full(n, np.nan)
        self.peak_squared = np.full(n, -np.inf)
        self.previous = None
        self.record = record
        if record:
            self.series = {name: np.full((n, steps + 1, 3), np.nan)
                           for name in ('position', 'velocity', 'force', 'position_error')}
            self.series['lyapunov'] = np.full((n, steps + 1), np.nan)
        if gains.scheme == 'discrete':
            self.law = _DiscreteStep(gains, model, mass, limit, self.clip)
        else:
            self.law = _ContinuousStep(gains, model, mass, limit, self.clip)

    def run(self) -> None:
        for k in range(self.steps + 1):
            f, e, lyap, position = self.law(self.b, self.v, self.reference, k)
            fx, fy, fz = f
            # A finite sum is the quick proof that every force is finite.
            if not math.isfinite(fx.sum() + fy.sum() + fz.sum()):
                bad = ~(np.isfinite(fx) & np.isfinite(fy) & np.isfinite(fz))
                self._stop(bad & self.alive, k)
            self._measure(k, f, e, lyap)
            if k == self.steps or not self.alive.any():
                break
            self._step(k, f, position)

    def _stop(self, which, k) -> None:
        """Vehicles in ``which`` keep samples 0 ... k-1 only."""
        self.samples[which] = k
        self.alive &= ~which

    def _measure(self, k, f, e, lyap) -> None:
        alive, everyone = self.alive, self.alive.all()
        fx, fy, fz = f
        ex, ey, ez = e
        # ‖b̃_k‖² and ‖F_k‖²: sqrt is monotone, so the tolerance test on the square against
        # largest_square_within() and the peak of the squares give exactly what the norms
        # would; the square roots are taken once, at the end.
        error = ex * ex + ey * ey + ez * ez
        thrust = fx * fx + fy * fy + fz * fz
        # eq. (35): the largest positive, finite 𝒱_{k+1} - 𝒱_k (dv_max starts at 0)
        if self.previous is not None:
            rise = lyap - self.previous
            up = (rise > self.dv_max) & (rise < np.inf)
            if not everyone:
                up &= alive
            self.dv_max[up] = rise[up]
        self.previous = lyap
        outside = ~(error <= self.inside)
        if not everyone:
            outside &= alive
        self.last_outside[outside] = k
        if everyone:
            self.final_error_squared = error
            np.maximum(self.peak_squared, thrust, out=self.peak_squared)
        else:
            np.copyto(self.final_error_squared, error, where=alive)
            np.copyto(self.peak_squared, np.maximum(self.peak_squared, thrust), where=alive)
        if self.record:
            rows = np.flatnonzero(alive)
            s = self.series
            for name, vector in (('position', self.b), ('velocity', self.v), ('force', f),
                                 ('position_error', e)):
                for c in range(3):
                    s[name][rows, k, c] = vector[c][rows]
            s['lyapunov'][rows, k] = lyap[rows]

    def _step(self, k, f, position) -> None:
        """The LGVI plant of eq. (4): b_{k+1} = b_k + Δt v_k, v_{k+1} = v_k + Δt (g + F/m).

        ``position`` is b_k + Δt v_k when the law has computed it already (the discrete law
        needs b̃_{k+1}), else None.
        """
        dt, m, g, b, v = self.dt, self.mass, self.gravity, self.b, self.v
        d = self.disturbance.at(k * dt)
        if position is None:
            position = [b[c] + dt * v[c] for c in range(3)]
        velocity = [v[c] + dt * (g[c] + (f[c] + d[c]) / m) for c in range(3)]
        # check_vector's rule, |x| <= 1e6 and finite; the extremes are the quick proof.
        state = position + velocity
        if not all(-STATE_LIMIT <= x.min() and x.max() <= STATE_LIMIT for x in state):
            outside = np.zeros(self.n, dtype=bool)
            for x in state:
                outside |= ~(np.abs(x) <= STATE_LIMIT)
            self._stop(outside & self.alive, k + 1)
        self.b, self.v = position, velocity

    def result(self, scheme, t_final) -> BatchRun:
        dt = self.dt
        last = self.last_outside
        # t_{last+1} = (last + 1)·Δt, as the scalar path's t_k = k·Δt (t_0 = 0 if never
        # outside, last = -1); NaN if still outside at the last sample, or no sample at all
        settle = np.where(last + 1 < self.samples, (last + 1) * dt, np.nan)
        peak = np.where(self.samples > 0, np.sqrt(self.peak_squared), np.nan)
        run = BatchRun(scheme, dt, t_final, self.steps, self.tolerance, self.dv_max, settle,
                       np.sqrt(self.final_error_squared), peak, self.samples < self.steps + 1,
                       self.samples)
        if self.record:
            for name, values in self.series.items():
                setattr(run, name, values)
        return run


def largest_square_within(tolerance: float) -> float:
    """The largest float x with sqrt(x) <= ``tolerance``.

    Because the correctly rounded sqrt is monotone, ``sqrt(q) <= tolerance`` holds exactly
    when ``q <= largest_square_within(tolerance)``, NaN included (both false).
    """
    x = tolerance * tolerance
    while x > 0.0 and math.sqrt(x) > tolerance:
        x = math.nextafter(x, -math.inf)
    while math.sqrt(math.nextafter(x, math.inf)) <= tolerance:
        x = math.nextafter(x, math.inf)
    return x


class _DiscreteStep:
    """F_k of eq. (26) for every vehicle: ``DiscreteFTSLaw.force_tuple`` on arrays.

    b̃_{k+1} and (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p} of step k are b̃_k and (b̃_kᵀPb̃_k)^{1-1/p} of
    step k+1, since the plant's b_{k+1} = b_k + Δt v_k is the one the law used (eq. 4); they
    are carried over instead of computed twice, which saves one power in three. The floats
    are those the scalar law computes afresh: b̃_k is the same subtraction, and
    (2·(½q))^{1-1/p} = q^{1-1/p} whenever 2·(½q) = q, which is checked (it fails only for
    q below 2^-1021, subnormal errors).
    """

    def __init__(self, gains: DiscreteBatchGains, model, mass, limit, clip):
        dt, g = model.dt, model.gravity
        self.dt, self.k = dt, mass / dt
        self.mg = (mass * g[0], mass * g[1], mass * g[2])
        self.P = (gains.P[:, 0].copy(), gains.P[:, 1].copy(), gains.P[:, 2].copy())
        self.beta, self.two_beta, self.kappa = gains.beta, 2.0 * gains.beta, gains.kappa
        self.r = 1.0 - 1.0 / gains.p
        self.limit, self.clip = limit, clip
        self.carry = None

    def __call__(self, b, v, reference, k):
        dt, r, beta, kappa = self.dt, self.r, self.beta, self.kappa
        pa, pe, pi = self.P
        bx, by, bz = b
        vx, vy, vz = v
        d1x, d1y, d1z = reference[k + 1][0]
        d2x, d2y, d2z = reference[k + 2][0]
        if self.carry is not None and self.carry[0] is b:
            _, (e0x, e0y, e0z), s0 = self.carry
        else:
            d0x, d0y, d0z = reference[k][0]
            # eq. (3): b̃_k = b_k - b^d_k
            e0x, e0y, e0z = bx - d0x, by - d0y, bz - d0z
            # V_k of eq. (5) with a diagonal P, as in the scalar law's diagonal branch
            v0 = 0.5 * (e0x * (pa * e0x) + e0y * (pe * e0y) + e0z * (pi * e0z))
            s0 = np.float_power(2.0 * v0, r)                         # (b̃_kᵀPb̃_k)^{1-1/p}
        # eq. (4): b_{k+1} = b_k + Δt v_k, b̃_{k+1} = b_{k+1} - b^d_{k+1}
        position = [bx + dt * vx, by + dt * vy, bz + dt * vz]
        e1x, e1y, e1z = position[0] - d1x, position[1] - d1y, position[2] - d1z
        q1 = e1x * (pa * e1x) + e1y * (pe * e1y) + e1z * (pi * e1z)
        s1 = np.float_power(q1, r)                                   # (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}
        # Lemma 3.2: ṽ_k Δt = b̃_{k+1} - b̃_k
        wx, wy, wz = e1x - e0x, e1y - e0y, e1z - e0z
        # eq. (16): l_k = ṽ_k Δt + β (b̃_{k+1} + b̃_k) / (b̃_kᵀPb̃_k)^{1-1/p}; the β-term is 0
        # at b̃_k = 0 exactly, as in DiscreteFTSLaw.force_tuple
        c0 = beta / np.maximum(s0, DENOMINATOR_FLOOR)
        on_reference = ~(s0 > 0.0)
        if on_reference.any():
            c0[on_reference] = 0.0
        lx, ly, lz = wx + c0 * (e1x + e0x), wy + c0 * (e1y + e0y), wz + c0 * (e1z + e0z)
        ll = lx * lx + ly * ly + lz * lz
        sl = np.float_power(ll, r)                                   # (l_kᵀl_k)^{1-1/p}
        L = (sl - kappa) / (sl + kappa)                              # 𝓛, eq. (30)
        # eq. (27) in the form of DiscreteFTSLaw: ṽ_{k+1}Δt = (s1 𝓛 l_k - 2β b̃_{k+1})/(s1 + β)
        den = s1 + beta
        a1, a2 = s1 * L / den, self.two_beta / den
        ux, uy, uz = a1 * lx - a2 * e1x, a1 * ly - a2 * e1y, a1 * lz - a2 * e1z
        # v_{k+1} = ṽ_{k+1} + (b^d_{k+2} - b^d_{k+1})/Δt; eq. (26) with F = -φ
        nx, ny, nz = (ux + d2x - d1x) / dt, (uy + d2y - d1y) / dt, (uz + d2z - d1z) / dt
        kk, (mgx, mgy, mgz) = self.k, self.mg
        f = (kk * (nx - vx) - mgx, kk * (ny - vy) - mgy, kk * (nz - vz) - mgz)
        if self.clip:
            f = _saturate(f, self.limit)
        exact = bool((2.0 * (0.5 * q1) == q1).all())
        self.carry = (position, (e1x, e1y, e1z), s1) if exact else None
        return f, (e0x, e0y, e0z), 0.5 * ll, position                # 𝒱_k, eq. (25)


class _ContinuousStep:
    """F_k of the sampled continuous law: ``SampledContinuousFTSLaw.force_tuple`` on arrays."""

    def __init__(self, gains: ContinuousBatchGains, model, mass, limit, clip):
        self.mass, self.gravity = mass, model.gravity
        self.P = (gains.P_r[:, 0].copy(), gains.P_r[:, 1].copy(), gains.P_r[:, 2].copy())
        self.kappa_t = gains.kappa_t
        r = 1.0 - 1.0 / gains.p
        self.minus_r, self.two_r = -r, 2.0 * r
        self.limit, self.clip = limit, clip

    def __call__(self, b, v, reference, k):
        pa, pe, pi = self.P
        minus_r, m, (gx, gy, gz) = self.minus_r, self.mass, self.gravity
        (bdx, bdy, bdz), (vdx, vdy, vdz), (adx, ady, adz) = reference[k]
        ex, ey, ez = b[0] - bdx, b[1] - bdy, b[2] - bdz                  # b̃
        wx, wy, wz = v[0] - vdx, v[1] - vdy, v[2] - vdz                  # ṽ
        px, py, pz = pa * ex, pe * ey, pi * ez                           # P_r b̃
        qx, qy, qz = pa * wx, pe * wy, pi * wz                           # P_r ṽ
        w = ex * px + ey * py + ez * pz                                  # b̃ᵀP_r b̃
        # (b̃ᵀP_r b̃)^{-(1-1/p)}, and 2r b̃ᵀP_r ṽ / w; both 0 at b̃ = 0 (σ = 0)
        wr = np.float_power(np.maximum(w, DENOMINATOR_FLOOR), minus_r)
        cross = self.two_r * (ex * qx + ey * qy + ez * qz) / w
        zero = ~(w > 0.0)
        if zero.any():
            wr[zero], cross[zero] = 0.0, 0.0
        sx, sy, sz = wx + px * wr, wy + py * wr, wz + pz * wr            # s = ṽ + σ
        # σ' = P_r ṽ w^{-r} - 2r w^{-r-1} (b̃ᵀP_r ṽ) P_r b̃
        dx, dy, dz = wr * (qx - cross * px), wr * (qy - cross * py), wr * (qz - cross * pz)
        ss = sx * sx + sy * sy + sz * sz
        k_s = self.kappa_t * np.float_power(ss, minus_r)               # ṡ = -κ_t s/(sᵀs)^r
        zero = ~(ss > 0.0)
        if zero.any():
            k_s[zero] = 0.0
        # ṽ' = ṡ - σ' ; v' = ṽ' + a_d ; F = m (v' - g)
        f = (m * (-k_s * sx - dx + adx - gx), m * (-k_s * sy - dy + ady - gy),
             m * (-k_s * sz - dz + adz - gz))
        if self.clip:
            f = _saturate(f, self.limit)
        return f, (ex, ey, ez), 0.5 * ss, None


def _saturate(f, limit):
    """``saturate`` of the scalar laws per vehicle: scale F to ‖F‖ ≤ limit where limit > 0."""
    fx, fy, fz = f
    norm = np.sqrt(fx * fx + fy * fy + fz * fz)
    over = (limit > 0.0) & (norm > limit)
    if not over.any():
        return f
    scale = np.where(over, limit / norm, 1.0)
    return (np.where(over, fx * scale, fx), np.where(over, fy * scale, fy),
            np.where(over, fz * scale, fz))


def vehicle(i: int, gains, initial: BatchInitial, model: VehicleModel, mass=None,
            disturbance: Disturbance | None = None, max_thrust=0.0):
    """The scalar (law, plant, initial state) of vehicle ``i`` of a batch.

    ``simulate(*vehicle(i, ...), ...)`` is the scalar path that vehicle ``i`` of
    :func:`simulate_batch` reproduces; the tests compare the two.
    """
    n = initial.position.shape[0]
    m = per_vehicle('mass', model.mass if mass is None else mass, n, MASS)
    limit = per_vehicle('max_thrust', max_thrust, n, CONTROLLER['max_thrust'])
    one = VehicleModel(float(m[i]), model.dt, model.gravity)
    return (gains.law_for(i, one, float(limit[i])), LGVIPlant(one, disturbance),
            initial.state_for(i))
