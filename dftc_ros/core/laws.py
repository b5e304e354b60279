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
The two position tracking laws: the paper's discrete FTS law and the sampled continuous one.

Each law is written once, in numpy over arrays of shape (..., 3): the state of one vehicle
is shape (3,), of N vehicles (N, 3), and the gains may be one value or one per vehicle, so
the controller node and a Monte Carlo batch run the same arithmetic. Both return a
:class:`LawOutput`: the force F_k (world frame, N, ``m v' = m g + F``) and the quantities of
the stability proof at sample k (the certificate).

The discrete law (Sec. III) closes l_{k+1} = 𝓛 l_k (eqs. 29-30) on the LGVI model of eq. (4)
to rounding, so 𝒱_k = ½ l_kᵀl_k never increases beyond float noise, whatever Δt is. That
holds only when the desired velocity is the discrete one, v^d_k = (b^d_{k+1} - b^d_k)/Δt,
which is why it takes positions at t_k, t_{k+1}, t_{k+2} and no analytic velocity.

The sampled continuous law (Sec. IV) is the reconstruction of docs/model.md: ref. [9]'s
eq. (17) is not given in the paper. It takes b_d, v_d, a_d at t_k and is held over the step.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from types import SimpleNamespace
from typing import NamedTuple

from dftc_ros.core.errors import InvalidParameterError, InvalidStateError, PreviewError
from dftc_ros.core.model import dot, gain_matrix, norm, VehicleModel
from dftc_ros.core.params import CONTROLLER, DOUBLE, ParamSpec
from dftc_ros.core.trajectory import Preview
import numpy as np

# A denominator (b̃ᵀPb̃)^{1-1/p} is floored here; it only matters when b̃_k is exactly zero,
# where eq. (16) is singular (docs/model.md, "Singular points").
DENOMINATOR_FLOOR = 1e-100
# Limits.min_thrust is in N; the table's min_thrust is a fraction of the weight (law_from).
_NEWTONS = ParamSpec('min_thrust', DOUBLE, 0.0, 'N', 'least thrust against gravity', 0.0, 1e6)


class LawOutput(NamedTuple):
    """
    F_k and the certificate of sample k; arrays of shape (...) or (..., 3).

    Attributes
    ----------
    force : numpy.ndarray
        F_k, N, world frame, after the limits (``Limits``: thrust, then tilt).
    position_error : numpy.ndarray
        b̃_k = b_k - b^d_k, m (eq. 3).
    velocity_error : numpy.ndarray
        ṽ_k, m/s: (b̃_{k+1} - b̃_k)/Δt for the discrete law (Lemma 3.2), v_k - v_d(t_k) for
        the sampled continuous one.
    surface : numpy.ndarray
        l_k of eq. (16) (m) for the discrete law; s_k (m/s) for the continuous one.
    position_lyapunov : numpy.ndarray
        V_k = ½ b̃_kᵀ P b̃_k (eq. 5).
    lyapunov : numpy.ndarray
        𝒱_k = ½ l_kᵀ l_k (eq. 25), or ½ s_kᵀ s_k for the continuous law.
    lyapunov_next : numpy.ndarray
        The law's prediction of 𝒱_{k+1}: 𝓛² 𝒱_k by eqs. (29)-(30) for the discrete law, the
        first-order 𝒱 + Δt·d𝒱/dt for the continuous one.
    saturated : numpy.ndarray of bool
        True where a limit changed the force; the certificate does not hold there.

    """

    force: np.ndarray
    position_error: np.ndarray
    velocity_error: np.ndarray
    surface: np.ndarray
    position_lyapunov: np.ndarray
    lyapunov: np.ndarray
    lyapunov_next: np.ndarray
    saturated: np.ndarray

    @property
    def thrust(self) -> np.ndarray:
        """f_k = ‖F_k‖, N."""
        return norm(self.force)


def _gain(name: str, value) -> np.ndarray:
    """
    Return a matrix gain as (3, 3), or one per vehicle as (N, 3, 3); each checked SPD.

    One per vehicle is given as (N, 3) diagonals or (N, 3, 3) matrices.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return gain_matrix(name, value)       # which names what is wrong
    if array.ndim == 2 and array.shape[1] == 3 and array.shape[0] != 3 or array.ndim == 3:
        rows = array if array.ndim == 3 else [np.diag(d) for d in array]
        return np.stack([gain_matrix(f'{name} of vehicle {i}', m) for i, m in enumerate(rows)])
    return gain_matrix(name, value)


# The laws compute on component-first vectors, shape (3, ...): x[0] is every vehicle's x, one
# contiguous row of a batch, so the sums of dot products and P x run over rows, not over
# strided columns of (N, 3) arrays (bench/batch_sim.py, docs/benchmarks.md). One vehicle's
# (3,) is the same in both layouts. Elementwise, the arithmetic and its order are those of
# model.dot and of M x summed in the order x, y, z, so the numbers are the same bits in
# either layout.
def _first(x: np.ndarray, batch: int) -> np.ndarray:
    """
    Return (..., 3) as (3, ...) with ``batch`` axes after the first, contiguous.

    A reference of fewer axes than the state gets axes of 1, to broadcast as in numpy.
    """
    x = np.asarray(x)
    if x.ndim == 1:
        return x.reshape((3,) + (1,) * batch) if batch else x
    return np.ascontiguousarray(np.moveaxis(x, -1, 0)[(slice(None),)
                                                      + (None,) * (batch + 1 - x.ndim)])


def _last(x: np.ndarray) -> np.ndarray:
    """Return (3, ...) as (..., 3): a view, whose components stay rows of memory."""
    return x if x.ndim == 1 else np.moveaxis(x, 0, -1)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """aᵀb of component-first vectors, summed in the order x, y, z (as model.dot)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _product(P: np.ndarray):
    """
    Return x ↦ P x on component-first vectors for a gain of shape (..., 3, 3).

    For a diagonal P, one product: it drops only products with P's zeros, which add exact
    zeros, so the two forms give the same numbers. A full P is summed in the order x, y, z. One
    gain for a batch of states broadcasts over it.
    """
    diagonal = np.diagonal(P, axis1=-2, axis2=-1)
    if np.array_equal(P, diagonal[..., None] * np.eye(3)):
        rows = _first(diagonal, P.ndim - 2)                            # (3, ...)
        return lambda x: _fit(rows, 1, x.ndim) * x
    M = np.ascontiguousarray(np.moveaxis(P, (-2, -1), (0, 1)))         # (3, 3, ...)

    def times(x):
        A = _fit(M, 2, x.ndim + 1)
        return A[:, 0] * x[0] + A[:, 1] * x[1] + A[:, 2] * x[2]
    return times


def _fit(a: np.ndarray, lead: int, ndim: int) -> np.ndarray:
    """Return ``a`` with axes of 1 after its ``lead`` component axes, up to ``ndim`` axes."""
    return a if a.ndim >= ndim else a.reshape(a.shape[:lead] + (1,) * (ndim - a.ndim)
                                              + a.shape[lead:])


def _positive_power(x: np.ndarray, r) -> np.ndarray:
    # np.power, not CPython's **: one vehicle and a batch go through the same (SIMD) loop, so
    # they round alike, and it is 5 times faster than np.float_power (libm's pow) over a batch.
    return np.power(x, r)


@dataclass(frozen=True, eq=False)
class Limits:
    """
    Output limits of a multirotor, the vertical first: thrust, N, and tilt, deg.

    The part of F against gravity at least ``min_thrust``, ‖F‖ at most ``max_thrust``, the
    tilt from up at most ``max_tilt``. 0 means no limit; each may be one value or one per
    vehicle (docs/model.md, "Output limits").

    """

    max_thrust: float | np.ndarray = 0.0
    max_tilt: float | np.ndarray = 0.0
    min_thrust: float | np.ndarray = 0.0

    def __post_init__(self):
        for name in ('max_thrust', 'max_tilt'):
            object.__setattr__(self, name, CONTROLLER[name].check_each(getattr(self, name)))
        object.__setattr__(self, 'min_thrust', _NEWTONS.check_each(self.min_thrust))
        low, high = np.asarray(self.min_thrust), np.asarray(self.max_thrust)
        if np.any((high > 0.0) & (low > high)):
            raise InvalidParameterError(f'min_thrust = {np.max(low):g} N is above max_thrust '
                                        f'= {np.min(high[high > 0.0]):g} N')
        tilt = np.asarray(self.max_tilt)
        object.__setattr__(self, '_tan_tilt', np.tan(np.radians(tilt)))
        # one value each: one vehicle's force is limited in floats (_apply_one)
        object.__setattr__(self, '_one', None if low.ndim or high.ndim or tilt.ndim else (
            float(low), float(high), float(tilt), float(self._tan_tilt)))

    def apply(self, force: np.ndarray, gravity: np.ndarray):
        """
        F limited, the vertical component first; returns (F, saturated).

        With u = -g/‖g‖ (up), F = f_u u + h (h ⟂ u):

            f_u' = min(max(f_u, min_thrust), max_thrust)
            ‖h'‖ = min(‖h‖, f_u' tan(max_tilt), √(max_thrust² − f_u'²))

        h' along h. The part against gravity is kept as long as the thrust allows it, and
        the horizontal gives way first (as PX4's position controller does); f_u' > 0 whenever
        ``min_thrust`` > 0, so F is never 0 and never points below the horizon. A limit of 0
        is no limit: with ``min_thrust`` 0, f_u' ≥ 0 under a tilt limit (F = 0 for a force
        below the horizon, the old rule), else |f_u'| ≤ ``max_thrust`` only. With gravity 0
        there is no up: only ``max_thrust`` acts, on ‖F‖. A non-finite F is returned as it
        came (the law refuses it).
        """
        if force.ndim == 1 and self._one is not None:
            return self._apply_one(force, gravity)
        low, high = np.asarray(self.min_thrust), np.asarray(self.max_thrust)
        tilt = np.asarray(self.max_tilt)
        if not (np.any(low > 0.0) or np.any(high > 0.0) or np.any(tilt > 0.0)):
            return force, np.zeros(force.shape[:-1], dtype=bool)
        g = np.sqrt(dot(gravity, gravity))
        up_axis = -gravity / g if g > 0.0 else np.zeros(3)
        up = dot(force, up_axis)                               # f_u, against gravity
        horizontal = force - up[..., None] * up_axis           # h
        h = norm(horizontal)
        ceiling = np.where(high > 0.0, high, np.inf)
        # f_u ≥ min_thrust; with none, ≥ 0 under a tilt limit (no cone holds a force below
        # the horizon), else only |f_u| ≤ max_thrust
        floor = np.maximum(np.where(low > 0.0, low, np.where(tilt > 0.0, 0.0, -np.inf)),
                           -ceiling)
        new_up = np.minimum(np.maximum(up, floor), ceiling) if g > 0.0 else up
        room = np.where(high > 0.0, np.sqrt(np.maximum(ceiling * ceiling - new_up * new_up,
                                                       0.0)), np.inf)
        if np.any(tilt > 0.0):
            room = np.minimum(room, np.where(tilt > 0.0, new_up * self._tan_tilt, np.inf))
        shrink = h > room
        scale = np.where(shrink, room / np.where(shrink, h, 1.0), 1.0)
        limited = new_up[..., None] * up_axis + scale[..., None] * horizontal
        saturated = shrink | (new_up != up)
        finite = np.isfinite(force).all(axis=-1)
        unchanged = ~saturated | ~finite
        return (np.where(unchanged[..., None], force, limited),
                saturated & finite)

    def _apply_one(self, force: np.ndarray, gravity: np.ndarray):
        """
        :meth:`apply` for one force and one value of each limit, in Python floats.

        The same operations in the same order (IEEE doubles, sqrt correctly rounded both
        ways), so the same numbers as the arrays' path (test_core_limits.py), at a tenth of
        the cost of numpy's calls on (3,) arrays: the controller at 1 kHz. Only a zero's sign
        may differ: Python's max(-0.0, 0.0) keeps the first, numpy's SIMD maximum the second.
        """
        low, high, tilt, tan_tilt = self._one
        no = np.bool_(False)
        if not (low > 0.0 or high > 0.0 or tilt > 0.0):
            return force, no
        f0, f1, f2 = force.tolist()
        if not (math.isfinite(f0) and math.isfinite(f1) and math.isfinite(f2)):
            return force, no                               # as it came: the law refuses it
        g0, g1, g2 = gravity.tolist()
        g = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
        u0, u1, u2 = (-gravity / g).tolist() if g > 0.0 else (0.0, 0.0, 0.0)
        up = f0 * u0 + f1 * u1 + f2 * u2
        h0, h1, h2 = f0 - up * u0, f1 - up * u1, f2 - up * u2
        h = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        ceiling = high if high > 0.0 else math.inf
        floor = max(low if low > 0.0 else (0.0 if tilt > 0.0 else -math.inf), -ceiling)
        new_up = min(max(up, floor), ceiling) if g > 0.0 else up
        room = math.sqrt(max(ceiling * ceiling - new_up * new_up, 0.0)) if high > 0.0 \
            else math.inf
        if tilt > 0.0:
            room = min(room, new_up * tan_tilt)
        shrink = h > room
        if not (shrink or new_up != up):
            return force, no
        scale = room / h if shrink else 1.0
        return (np.array([new_up * u0 + scale * h0, new_up * u1 + scale * h1,
                          new_up * u2 + scale * h2]), np.bool_(True))


class _Law:
    """What both laws share: the model, the gains, the limits and the checked entry point."""

    preview_points = 0
    scheme = ''

    def __init__(self, model: VehicleModel, gains, limits: Limits | None = None):
        self.model, self.gains, self.limits = model, gains, limits or Limits()
        # the model's constants for component-first (3, ...) arrays: m, m/Δt
        self._m = np.asarray(model.mass)
        self._m_dt = self._m / model.dt
        # the batch axes the parameters bring: a state (3,) with masses or gains one per
        # vehicle (N,) is N vehicles in that state, as numpy broadcasts (..., 3) arrays
        given = vars(gains)
        self._batch = max([self._m.ndim]
                          + [np.ndim(given[k]) for k in ('beta', 'kappa', 'kappa_t', 'p')
                             if k in given]
                          + [np.ndim(given[k]) - 2 for k in ('P', 'P_r') if k in given])
        for name in ('max_tilt', 'min_thrust'):
            if np.any(np.asarray(getattr(self.limits, name)) > 0.0) and not np.any(
                    model.gravity):
                raise InvalidParameterError(f'{name} needs a nonzero gravity: it is measured '
                                            'along the direction opposite to it')

    def force(self, position, velocity, preview: Preview) -> LawOutput:
        """
        F_k and the certificate from b_k (m), v_k (m/s) and the preview from t_k.

        Raises
        ------
        PreviewError
            If the preview has fewer points than the law needs.
        InvalidStateError
            If the force is not finite (a state far outside any flight envelope).

        """
        if len(preview) < self.preview_points:
            raise PreviewError(f'preview has {len(preview)} points; the {self.scheme} law '
                               f'needs {self.preview_points} (t_k ... '
                               f't_k+{self.preview_points - 1})')
        out = self.step(np.asarray(position, dtype=float), np.asarray(velocity, dtype=float),
                        preview)
        if not np.isfinite(out.force).all():
            raise InvalidStateError(f'{self.scheme} law gave a non-finite force '
                                    f'{out.force.tolist()} for position '
                                    f'{np.asarray(position).tolist()}, velocity '
                                    f'{np.asarray(velocity).tolist()}')
        return out

    def step(self, b: np.ndarray, v: np.ndarray, preview: Preview) -> LawOutput:
        """Apply the law on arrays, unchecked: non-finite forces are returned as they come."""
        raise NotImplementedError  # pragma: no cover - interface

    def lyapunov_floor(self, error: float) -> float:
        """
        Return the largest 𝒱 an error of ``error`` m can make by itself (one vehicle).

        A vehicle within ``error`` of the reference in position, and of ``error``/Δt in
        velocity, has at most this 𝒱: below it, a rise of 𝒱 is what the error explains (the
        controller's judgement, docs/model.md "When 𝒱 rises"). The β-term of eq. (16) (the
        σ-term of the continuous law) is not Lipschitz at b̃ = 0: it grows as
        error^(1 - 2(1 - 1/p)), so a model error of 1e-12 m can carry 𝒱 far above 1e-20.
        """
        raise NotImplementedError  # pragma: no cover - each law has its own

    def _batch_of(self, *vectors) -> int:
        """Return the number of batch axes of the arithmetic for these (..., 3) inputs."""
        return max(self._batch, *(np.ndim(x) - 1 for x in vectors))

    def _limited(self, force, *certificate) -> LawOutput:
        with np.errstate(invalid='ignore'):   # a non-finite force is refused by force()
            force, saturated = self.limits.apply(force, self.model.gravity)
        return LawOutput(force, *certificate, saturated)


@dataclass(frozen=True, eq=False)
class DiscreteGains:
    """
    Gains of the discrete law: P (SPD, eq. 5), β > 0, κ > 0, p ∈ (1, 2).

    ``P`` is 1, 3 or 9 numbers (scalar, diagonal, row-major), stored as a (3, 3) matrix; or
    one per vehicle, (N, 3) diagonals or (N, 3, 3). β, κ, p: a number or one per vehicle.
    """

    P: np.ndarray = CONTROLLER['P'].default
    beta: float | np.ndarray = CONTROLLER['beta'].default
    kappa: float | np.ndarray = CONTROLLER['kappa'].default
    p: float | np.ndarray = CONTROLLER['p'].default

    def __post_init__(self):
        object.__setattr__(self, 'P', _gain('P', self.P))
        object.__setattr__(self, 'times_P', _product(self.P))     # x ↦ P x
        for name in ('beta', 'kappa', 'p'):
            object.__setattr__(self, name, CONTROLLER[name].check_each(getattr(self, name)))


class DiscreteFTSLaw(_Law):
    """
    φ_k of Theorem 3.1, returned as the world-frame force F_k = -φ_k (docs/model.md).

    Parameters
    ----------
    model : VehicleModel
        m (kg), Δt (s), gravity (m/s²).
    gains : DiscreteGains
        P, β, κ, p.
    limits : Limits, optional
        ``max_thrust``, ``max_tilt``; a limited force is flagged in the certificate.

    """

    preview_points = 3
    scheme = 'discrete'

    def lyapunov_floor(self, error):
        # 𝒱 = ½ lᵀl, eq. (25); l_k of eq. (16): |ṽ_kΔt| ≤ 2ε, |b̃_{k+1} + b̃_k| ≤ 2ε,
        # b̃ᵀPb̃ ≥ λ_min(P) ε²
        r = 1.0 - 1.0 / float(self.gains.p)
        term = 2.0 * float(self.gains.beta) * error ** (1.0 - 2.0 * r)
        return 0.5 * (2.0 * error + term / np.linalg.eigvalsh(self.gains.P)[0] ** r) ** 2

    def step(self, b, v, preview):
        dt = self.model.dt
        P, beta, kappa = self.gains.times_P, self.gains.beta, self.gains.kappa
        r = 1.0 - 1.0 / self.gains.p
        n = self._batch_of(b, v, *(point.position for point in preview[:3]))
        b, v = _first(b, n), _first(v, n)
        d0, d1, d2 = (_first(point.position, n) for point in preview[:3])
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            e0 = b - d0                                          # b̃_k, eq. (3)
            # eq. (4): b_{k+1} = b_k + Δt v_k is known at k, hence b̃_{k+1} = b_{k+1} - b^d_{k+1}
            e1 = b + dt * v - d1
            w = e1 - e0                                          # ṽ_k Δt (Lemma 3.2)
            V = 0.5 * _dot(e0, P(e0))                            # V_k, eq. (5)
            s0 = _positive_power(2.0 * V, r)                     # (b̃_kᵀPb̃_k)^{1-1/p}
            s1 = _positive_power(_dot(e1, P(e1)), r)             # (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}
            # eq. (16): l_k = ṽ_k Δt + β (b̃_{k+1} + b̃_k) / (b̃_kᵀPb̃_k)^{1-1/p}. At b̃_k = 0 the
            # β-term is taken as 0, its value on the l = 0 manifold (docs/model.md, "Singular
            # points"); l_{k+1} = 𝓛 l_k holds for any l_k, so the certificate is unaffected.
            c0 = np.where(s0 > 0.0, beta / np.maximum(s0, DENOMINATOR_FLOOR), 0.0)
            l_k = w + c0 * (e1 + e0)
            ll = _dot(l_k, l_k)
            sl = _positive_power(ll, r)                          # (l_kᵀl_k)^{1-1/p}
            L = (sl - kappa) / (sl + kappa)                      # 𝓛, eq. (30)
            # eq. (27), numerator and denominator divided by (1 + κ/(lᵀl)^{1-1/p}) and
            # multiplied by (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}:
            #   ṽ_{k+1}Δt = (s1 𝓛 l_k - 2β b̃_{k+1}) / (s1 + β).
            # The two forms are equal; this one is finite at l_k = 0 and b̃_{k+1} = 0.
            den = s1 + beta
            u = (s1 * L / den) * l_k - (2.0 * beta / den) * e1
            # v_{k+1} = ṽ_{k+1} + v^d_{k+1}, v^d_{k+1} = (b^d_{k+2} - b^d_{k+1})/Δt
            v_next = (u + d2 - d1) / dt
            # eq. (26) with F = -φ: m v_{k+1} = m v_k + Δt (m g + F_k)
            force = self._m_dt * (v_next - v) - self._m * _first(self.model.gravity, n)
            lyapunov = 0.5 * ll                                  # 𝒱_k, eq. (25)
            lyapunov_next = L * L * lyapunov                     # 𝓛² 𝒱_k, eqs. (29)-(30)
        return self._limited(_last(force), _last(e0), _last(w * (1.0 / dt)), _last(l_k), V,
                             lyapunov, lyapunov_next)


@dataclass(frozen=True, eq=False)
class ContinuousGains:
    """Gains of the sampled continuous law: P_r (SPD), κ_t > 0, p ∈ (1, 2); as DiscreteGains."""

    P_r: np.ndarray = CONTROLLER['P_r'].default
    kappa_t: float | np.ndarray = CONTROLLER['kappa_t'].default
    p: float | np.ndarray = CONTROLLER['p'].default

    def __post_init__(self):
        object.__setattr__(self, 'P_r', _gain('P_r', self.P_r))
        object.__setattr__(self, 'times_P_r', _product(self.P_r))  # x ↦ P_r x
        for name in ('kappa_t', 'p'):
            object.__setattr__(self, name, CONTROLLER[name].check_each(getattr(self, name)))


class SampledContinuousFTSLaw(_Law):
    """
    The continuous FTS law sampled at t_k and held for Δt (docs/model.md).

        s = ṽ + P_r b̃ / (b̃ᵀP_r b̃)^{1-1/p}          (sliding vector)
        ṡ = -κ_t s / (sᵀs)^{1-1/p}                   (its FTS dynamics)

    solved for the force of the continuous model m ṽ' = m g + F - m a_d (eq. 2 with
    F = -φ), with the analytic v_d(t_k), a_d(t_k). Its Lyapunov value is 𝒱_k = ½ s_kᵀs_k.
    Parameters as :class:`DiscreteFTSLaw`, with :class:`ContinuousGains`.
    """

    preview_points = 1
    scheme = 'continuous'

    def __init__(self, model: VehicleModel, gains, limits: Limits | None = None):
        super().__init__(model, gains, limits)
        # the floor's power, taken where b̃ᵀP_r b̃ is below it (one per vehicle, per run)
        self._floor_power = _positive_power(DENOMINATOR_FLOOR, -(1.0 - 1.0 / gains.p))

    def lyapunov_floor(self, error):
        # 𝒱 = ½ sᵀs: |ṽ| ≤ ε/Δt, |P_r b̃| ≤ λ_max ε, b̃ᵀP_r b̃ ≥ λ_min ε²
        r = 1.0 - 1.0 / float(self.gains.p)
        low, *_, high = np.linalg.eigvalsh(self.gains.P_r)
        term = high * error ** (1.0 - 2.0 * r) / low ** r
        return 0.5 * (error / self.model.dt + term) ** 2

    def step(self, b, v, preview):
        dt = self.model.dt
        P, kappa_t = self.gains.times_P_r, self.gains.kappa_t
        r = 1.0 - 1.0 / self.gains.p
        point = preview[0]
        n = self._batch_of(b, v, point.position, point.velocity, point.acceleration)
        g = _first(self.model.gravity, n)
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            e = _first(b, n) - _first(point.position, n)         # b̃
            w = _first(v, n) - _first(point.velocity, n)         # ṽ
            Pe, Pw = P(e), P(w)
            W = _dot(e, Pe)                                      # b̃ᵀP_r b̃
            # (b̃ᵀP_r b̃)^{-(1-1/p)}, and 2r b̃ᵀP_r ṽ / w; both 0 at b̃ = 0 (σ = 0 there)
            wr = np.where(W > DENOMINATOR_FLOOR, _positive_power(W, -r),
                          np.where(W > 0.0, self._floor_power, 0.0))
            cross = np.where(W > 0.0, 2.0 * r * _dot(e, Pw) / W, 0.0)
            s = w + Pe * wr                                      # s = ṽ + σ
            # σ' = P_r ṽ w^{-r} - 2r w^{-r-1} (b̃ᵀP_r ṽ) P_r b̃
            sigma_rate = wr * (Pw - cross * Pe)
            ss = _dot(s, s)
            rate = np.where(ss > 0.0, -(kappa_t * _positive_power(ss, -r)), -0.0)  # ṡ = rate·s
            # ṽ' = ṡ - σ' ; v' = ṽ' + a_d ; F = m (v' - g)
            force = self._m * (rate * s - sigma_rate + _first(point.acceleration, n) - g)
            lyapunov = 0.5 * ss
            lyapunov_next = lyapunov + dt * rate * ss
        return self._limited(_last(force), _last(e), _last(w), _last(s), 0.5 * W, lyapunov,
                             lyapunov_next)


def feedforward_thrust(model: VehicleModel, acceleration) -> np.ndarray:
    """m‖a_d − g‖, N: the thrust that flying a_d takes with no tracking error (eq. 2)."""
    return norm(np.asarray(model.mass)[..., None] * (np.asarray(acceleration) - model.gravity))


LAWS = {law.scheme: law for law in (DiscreteFTSLaw, SampledContinuousFTSLaw)}
#: Figure titles of the schemes.
SCHEME_TITLES = {'discrete': 'Discrete-time FTS', 'continuous': 'Sampled continuous FTS'}


def weight_of(settings) -> float:
    """Return m‖g‖, N, of a ``ControllerSettings`` (one per vehicle if the mass is)."""
    return settings.mass * float(np.sqrt(sum(g * g for g in settings.gravity)))


def max_thrust_of(settings) -> float:
    """Return the thrust limit, N, that ``thrust_to_weight`` gives: that multiple of m‖g‖."""
    return settings.thrust_to_weight * weight_of(settings)


#: The settings that :func:`law_from` takes one per vehicle, for a batch.
PER_VEHICLE = ('mass', 'P', 'beta', 'kappa', 'beta_rate', 'kappa_rate', 'p', 'P_r', 'kappa_t')


def law_from(settings, **per_vehicle) -> DiscreteFTSLaw | SampledContinuousFTSLaw:
    """
    Return the law that a ``ControllerSettings`` selects: ``scheme`` picks it, here only.

    ``per_vehicle`` gives settings of ``PER_VEHICLE`` one value per vehicle (arrays of N, P
    and P_r as (N, 3) diagonals or (N, 3, 3)): vehicle i of the batch gets the law of the
    settings with its values, by the same rules (its thrust limit from its own mass, β and κ
    from its rates). An InvalidParameterError names any other key.
    """
    if set(per_vehicle) - set(PER_VEHICLE):
        raise InvalidParameterError(f'law_from takes one per vehicle only '
                                    f'{", ".join(PER_VEHICLE)}; got {", ".join(per_vehicle)}')
    if per_vehicle:
        settings = SimpleNamespace(**settings.as_parameters() | per_vehicle)
    model = VehicleModel(settings.mass, settings.dt, settings.gravity)
    limits = Limits(settings.max_thrust or max_thrust_of(settings), settings.max_tilt,
                    settings.min_thrust * weight_of(settings))
    if settings.scheme == 'continuous':
        return SampledContinuousFTSLaw(
            model, ContinuousGains(settings.P_r, settings.kappa_t, settings.p), limits)
    beta, kappa = discrete_gains_of(settings)
    return DiscreteFTSLaw(model, DiscreteGains(settings.P, beta, kappa, settings.p), limits)


def ignored_gains(settings) -> list[str]:
    """
    Say which raw gains of a one-vehicle ``ControllerSettings`` the rates override, if any.

    ``beta`` (``kappa``) acts only with ``beta_rate`` (``kappa_rate``) 0: a raw gain set beside
    a rate would be ignored without a word (a user who tunes ``beta`` on the defaults).
    """
    if settings.scheme != 'discrete':
        return []
    beta, kappa = discrete_gains_of(settings)
    said = []
    for name, rate, used in (('beta', 'beta_rate', beta), ('kappa', 'kappa_rate', kappa)):
        given, default = getattr(settings, name), CONTROLLER[name].default
        if np.size(given) == 1 and float(given) != default and np.any(getattr(settings, rate)):
            said.append(f'{name} = {float(given):g} is not used: {rate} = '
                        f'{float(getattr(settings, rate)):g} sets {name} = {float(used):.4g} at '
                        f'dt = {settings.dt:g} s; set {rate}:=0.0 to fly the raw {name}, or '
                        f'tune {rate} (docs/model.md, "Gains per second")')
    return said


def discrete_gains_of(settings) -> tuple:
    """
    (β, κ) of a ``ControllerSettings``: from the rates where given, else the raw gains.

    The discrete law's β and κ act per step. On l = 0 the error shrinks by about 2β/s_k of
    itself each step (eq. 19), s_k = (b̃_kᵀPb̃_k)^{1-1/p} independent of Δt: β = beta_rate·Δt
    keeps that rate per second. κ acts on l_k, which is Δt times a velocity (eq. 16), against
    (l_kᵀl_k)^{1-1/p} ∝ Δt^{2-2/p} (eq. 30): κ = kappa_rate·Δt^{3-2/p} keeps its rate per second
    (docs/model.md, "Gains per second"). Rates one per vehicle are all given or all 0.
    """
    beta = settings.beta_rate * settings.dt if np.any(settings.beta_rate) else settings.beta
    kappa = (settings.kappa_rate * settings.dt ** (3.0 - 2.0 / settings.p)
             if np.any(settings.kappa_rate) else settings.kappa)
    return beta, kappa
