"""The discrete-time FTS position tracking law of the paper, eqs. (16), (26), (27).

With the LGVI model of eq. (4) the closed loop satisfies l_{k+1} = 𝓛 l_k (eqs. 29-30) to
rounding, so 𝒱_k = ½ l_kᵀl_k never increases beyond float noise, whatever Δt is. That holds
only when the desired velocity is the discrete one, v^d_k = (b^d_{k+1} - b^d_k)/Δt, which is
why the law takes positions at t_k, t_{k+1}, t_{k+2} and no analytic velocity.

The arithmetic is on plain floats: for 3-vectors CPython floats are several times faster
than small numpy arrays (docs/benchmarks.md); ``dftc_ros.core.reference`` holds the same
equations in numpy as the cross-check. ``DiscreteFTSLaw.force_tuple`` is the hot path: a
function built by :func:`discrete_step` whenever the model, the gains or the thrust limit
is set, with the step's constants in closure cells (quadratic forms and saturation inlined,
shorter for a diagonal P; plain tuples out). ``DiscreteFTSLaw.force_from`` is the same
function returning a :class:`ForceCommand`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from math import isfinite

from dftc_ros.core.certificate import Certificate, ForceCommand
from dftc_ros.core.errors import InvalidParameterError, InvalidStateError, PreviewError
from dftc_ros.core.model import Matrix, State, VehicleModel, gain_matrix
from dftc_ros.core.params import CONTROLLER
from dftc_ros.core.trajectory import Preview

# A denominator (b̃ᵀPb̃)^{1-1/p} is floored here; it only matters when b̃_k is exactly zero,
# where eq. (16) is singular (docs/model.md, "Singular points").
DENOMINATOR_FLOOR = 1e-100


@dataclass(frozen=True)
class DiscreteGains:
    """Gains of the discrete law: P (SPD, eq. 5), β > 0, κ > 0, p ∈ (1, 2).

    ``P`` may be given as a scalar, 3 diagonal values or 9 row-major values; it is stored as
    the 9-tuple of the full matrix.
    """

    P: Matrix = (4.0,)
    beta: float = CONTROLLER['beta'].default
    kappa: float = CONTROLLER['kappa'].default
    p: float = CONTROLLER['p'].default

    def __post_init__(self):
        object.__setattr__(self, 'P', gain_matrix('P', self.P))
        for name in ('beta', 'kappa', 'p'):
            object.__setattr__(self, name, CONTROLLER[name].check(getattr(self, name)))


def quadratic_form(P: Matrix, x: float, y: float, z: float) -> float:
    """xᵀ P x for a row-major 3×3 matrix P."""
    a, b, c, d, e, f, g, h, i = P
    return x * (a * x + b * y + c * z) + y * (d * x + e * y + f * z) + z * (g * x + h * y + i * z)


def is_diagonal(P: Matrix) -> bool:
    """True when the off-diagonal entries of a row-major 3×3 matrix are all zero."""
    return not any(P[i] for i in (1, 2, 3, 5, 6, 7))


def saturate(fx: float, fy: float, fz: float, max_thrust: float):
    """Scale F to ‖F‖ ≤ max_thrust (0 = no limit); return (fx, fy, fz, clipped)."""
    if max_thrust > 0.0:
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm > max_thrust:
            scale = max_thrust / norm
            return fx * scale, fy * scale, fz * scale, True
    return fx, fy, fz, False


def output_limit(max_thrust: float, max_tilt: float, gravity):
    """The saturation of F_k for the limits given, or None when there is none.

    Tilt first: the tilt is the angle between F and u = -g/‖g‖ (up, against gravity). Beyond
    ``max_tilt`` the component of F along u is kept and the rest shrunk to tan(max_tilt)
    times it (altitude before the horizontal, as multirotor position controllers do); a
    force with no component along u cannot be flown by a thrust within the tilt cone and
    becomes 0. Then the whole vector is scaled to ‖F‖ ≤ ``max_thrust``, which keeps its tilt.

    Parameters
    ----------
    max_thrust : float
        N; 0 means no limit.
    max_tilt : float
        Degrees, in [0, 90); 0 means no limit.
    gravity : 3-sequence of float
        m/s²; must not be zero when ``max_tilt`` is set.

    Returns
    -------
    callable or None
        ``limit(fx, fy, fz) -> (fx, fy, fz, clipped)``.

    Raises
    ------
    InvalidParameterError
        For a tilt limit without gravity (no "up" to measure the tilt from).
    """
    if not max_tilt:
        if not max_thrust:
            return None
        return functools.partial(saturate, max_thrust=max_thrust)
    gx, gy, gz = gravity
    g = math.sqrt(gx * gx + gy * gy + gz * gz)
    if g == 0.0:
        raise InvalidParameterError('max_tilt needs a nonzero gravity: the tilt is measured '
                                    'from the direction opposite to it')
    ux, uy, uz = -gx / g, -gy / g, -gz / g
    tan_max = math.tan(math.radians(max_tilt))

    def limit(fx, fy, fz):
        up = fx * ux + fy * uy + fz * uz                   # the component against gravity
        clipped = False
        if up <= 0.0:
            if fx or fy or fz:
                fx, fy, fz, clipped = 0.0, 0.0, 0.0, True
        else:
            hx, hy, hz = fx - up * ux, fy - up * uy, fz - up * uz
            h = math.sqrt(hx * hx + hy * hy + hz * hz)
            if h > up * tan_max:
                scale = up * tan_max / h
                fx, fy, fz = up * ux + scale * hx, up * uy + scale * hy, up * uz + scale * hz
                clipped = True
        fx, fy, fz, thrust_clipped = saturate(fx, fy, fz, max_thrust)
        return fx, fy, fz, clipped or thrust_clipped
    return limit


_new = tuple.__new__


def command(force, position_error, velocity_error, surface, position_lyapunov, lyapunov,
            lyapunov_next, saturated) -> ForceCommand:
    """``ForceCommand(force, Certificate(...))``, built by ``tuple.__new__``.

    Both are named tuples; ``tuple.__new__`` skips the Python-level ``__new__`` that
    ``namedtuple`` generates, and builds the same objects.
    """
    return _new(ForceCommand, (force, _new(Certificate, (
        position_error, velocity_error, surface, position_lyapunov, lyapunov, lyapunov_next,
        saturated))))


class StepConstants:
    """``model``, ``gains``, ``max_thrust`` and ``max_tilt`` of a law, with its step functions.

    Setting any of them rebuilds ``force_tuple`` and ``force_from`` on the instance (by the
    subclass's ``_step``), so the hot path reads its constants from closure cells instead of
    attribute chains or a tuple to unpack, and never a stale value.
    """

    def __init__(self, model: VehicleModel, gains, max_thrust: float = 0.0,
                 max_tilt: float = 0.0):
        self._model, self._gains, self._max_thrust = model, gains, 0.0
        self._max_tilt = CONTROLLER['max_tilt'].check(max_tilt)
        self.max_thrust = max_thrust

    @property
    def model(self) -> VehicleModel:
        """The vehicle model: m (kg), Δt (s), gravity (m/s²)."""
        return self._model

    @model.setter
    def model(self, value: VehicleModel) -> None:
        self._model = value
        self._build()

    @property
    def gains(self):
        """The gains of the law."""
        return self._gains

    @gains.setter
    def gains(self, value) -> None:
        self._gains = value
        self._build()

    def _limit(name: str, doc: str):  # noqa: N805 - a property factory of the class body
        """A property for an output limit: checked by the parameter table, rebuilds on set."""
        def get(self):
            return getattr(self, '_' + name)

        def set_(self, value):
            setattr(self, '_' + name, CONTROLLER[name].check(value))
            self._build()
        return property(get, set_, doc=doc)

    max_thrust = _limit('max_thrust', 'Limit of ‖F_k‖, N; 0 means no limit.')
    max_tilt = _limit('max_tilt', 'Limit of the angle between F_k and the direction opposite '
                                  'to gravity, degrees; 0 means no limit.')
    del _limit

    def _build(self) -> None:
        limits = self._max_thrust, self._max_tilt
        self.force_tuple = self._step(self._model, self._gains, *limits, certified=False)
        self.force_from = self._step(self._model, self._gains, *limits, certified=True)

    # the subclass's step factory: (model, gains, max_thrust, max_tilt, certified=) -> function
    _step = None


def discrete_step(model: VehicleModel, gains: DiscreteGains, max_thrust: float = 0.0,
                  max_tilt: float = 0.0, certified: bool = False):
    """φ_k of eqs. (16), (26), (27) as a function of (b_k, v_k, b^d_k, b^d_{k+1}, b^d_{k+2}).

    The constants of the step (m/Δt, m g, the entries of P, ...) are computed here once and
    read from closure cells by the returned function; whether P is diagonal and whether the
    output is limited (:func:`output_limit`) are decided here too.

    Parameters
    ----------
    model : VehicleModel
        m (kg), Δt (s), gravity (m/s²).
    gains : DiscreteGains
        P, β, κ, p.
    max_thrust : float
        N; 0 means no limit.
    max_tilt : float
        Degrees; 0 means no limit (:func:`output_limit`).
    certified : bool
        Return a :class:`ForceCommand` (as :func:`command` builds it) instead of a tuple.

    Returns
    -------
    callable
        ``step(b, v, d0, d1, d2)``: ``DiscreteFTSLaw.force_tuple``, or with ``certified``
        ``DiscreteFTSLaw.force_from``.
    """
    dt = model.dt
    k, inv_dt = model.mass / dt, 1.0 / dt
    mgx, mgy, mgz = (model.mass * g for g in model.gravity)
    pa, pb, pc, pd, pe, pf, pg, ph, pi = gains.P
    beta, two_beta, kappa = gains.beta, 2.0 * gains.beta, gains.kappa
    beta_floor = beta / DENOMINATOR_FLOOR
    r = 1.0 - 1.0 / gains.p
    diagonal = is_diagonal(gains.P)
    limit = output_limit(max_thrust, max_tilt, model.gravity)

    def step(b, v, d0, d1, d2):
        bx, by, bz = b
        vx, vy, vz = v
        d0x, d0y, d0z = d0
        d1x, d1y, d1z = d1
        d2x, d2y, d2z = d2
        # eq. (3): b̃_k = b_k - b^d_k
        e0x, e0y, e0z = bx - d0x, by - d0y, bz - d0z
        # eq. (4): b_{k+1} = b_k + Δt v_k is known at k, hence b̃_{k+1} = b_{k+1} - b^d_{k+1}
        e1x, e1y, e1z = bx + dt * vx - d1x, by + dt * vy - d1y, bz + dt * vz - d1z
        # Lemma 3.2: ṽ_k Δt = b̃_{k+1} - b̃_k
        wx, wy, wz = e1x - e0x, e1y - e0y, e1z - e0z
        if diagonal:    # the products with P's zeros, dropped, would add exact zeros
            q0 = e0x * (pa * e0x) + e0y * (pe * e0y) + e0z * (pi * e0z)
            q1 = e1x * (pa * e1x) + e1y * (pe * e1y) + e1z * (pi * e1z)
        else:
            q0 = (e0x * (pa * e0x + pb * e0y + pc * e0z) + e0y * (pd * e0x + pe * e0y + pf * e0z)
                  + e0z * (pg * e0x + ph * e0y + pi * e0z))
            q1 = (e1x * (pa * e1x + pb * e1y + pc * e1z) + e1y * (pd * e1x + pe * e1y + pf * e1z)
                  + e1z * (pg * e1x + ph * e1y + pi * e1z))
        v0 = 0.5 * q0                                            # V_k, eq. (5)
        s0 = (2.0 * v0) ** r                                     # (b̃_kᵀPb̃_k)^{1-1/p}
        s1 = q1 ** r                                             # (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}
        # eq. (16): l_k = ṽ_k Δt + β (b̃_{k+1} + b̃_k) / (b̃_kᵀPb̃_k)^{1-1/p}. At b̃_k = 0 the
        # β-term is taken as 0, its value on the l = 0 manifold (docs/model.md, "Singular
        # points"); l_{k+1} = 𝓛 l_k holds for any l_k, so the certificate is unaffected.
        c0 = beta / s0 if s0 > DENOMINATOR_FLOOR else beta_floor if s0 > 0.0 else 0.0
        lx, ly, lz = wx + c0 * (e1x + e0x), wy + c0 * (e1y + e0y), wz + c0 * (e1z + e0z)
        ll = lx * lx + ly * ly + lz * lz
        sl = ll ** r                                             # (l_kᵀl_k)^{1-1/p}
        L = (sl - kappa) / (sl + kappa)                          # 𝓛, eq. (30)
        # eq. (27), numerator and denominator divided by (1 + κ/(lᵀl)^{1-1/p}) and multiplied
        # by (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}: ṽ_{k+1}Δt = (s1 𝓛 l_k - 2β b̃_{k+1}) / (s1 + β).
        # The two forms are equal; this one is finite at l_k = 0 and b̃_{k+1} = 0.
        den = s1 + beta
        a1, a2 = s1 * L / den, two_beta / den
        ux, uy, uz = a1 * lx - a2 * e1x, a1 * ly - a2 * e1y, a1 * lz - a2 * e1z
        # v_{k+1} = ṽ_{k+1} + v^d_{k+1}, v^d_{k+1} = (b^d_{k+2} - b^d_{k+1})/Δt
        nx = (ux + d2x - d1x) / dt
        ny = (uy + d2y - d1y) / dt
        nz = (uz + d2z - d1z) / dt
        # eq. (26) with F = -φ: m v_{k+1} = m v_k + Δt (m g + F_k)
        fx, fy, fz = k * (nx - vx) - mgx, k * (ny - vy) - mgy, k * (nz - vz) - mgz
        if not (isfinite(fx) and isfinite(fy) and isfinite(fz)):
            raise InvalidStateError(
                f'discrete law gave a non-finite force ({fx}, {fy}, {fz}) for position {b}, '
                f'velocity {v}')
        clipped = False
        if limit is not None:                                   # max_thrust, max_tilt
            fx, fy, fz, clipped = limit(fx, fy, fz)
        lyap = 0.5 * ll                                          # 𝒱_k, eq. (25)
        if certified:                                            # command(), inlined
            return _new(ForceCommand, ((fx, fy, fz), _new(Certificate, (
                (e0x, e0y, e0z), (wx * inv_dt, wy * inv_dt, wz * inv_dt), (lx, ly, lz), v0,
                lyap, L * L * lyap, clipped))))
        return ((fx, fy, fz), (e0x, e0y, e0z), (wx * inv_dt, wy * inv_dt, wz * inv_dt),
                (lx, ly, lz), v0, lyap, L * L * lyap, clipped)

    return step


class DiscreteFTSLaw(StepConstants):
    """φ_k of Theorem 3.1, returned as the world-frame force F_k = -φ_k (docs/model.md).

    Parameters
    ----------
    model : VehicleModel
        m (kg), Δt (s), gravity (m/s²).
    gains : DiscreteGains
        P, β, κ, p.
    max_thrust : float
        N; 0 means no limit. A clipped force is flagged in the certificate.
    max_tilt : float
        Degrees, angle of F_k from the direction opposite to gravity; 0 means no limit
        (:func:`output_limit`). A tilted-back force is flagged in the certificate too.

    Attributes
    ----------
    force_tuple : callable
        ``force_tuple(b, v, d0, d1, d2) -> tuple``, the hot path: b_k (m) and v_k (m/s),
        world frame, assumed finite; b^d_k, b^d_{k+1}, b^d_{k+2} (m) on the Δt grid, each a
        3-sequence of float. Returns ``(force, position_error, velocity_error, surface,
        position_lyapunov, lyapunov, lyapunov_next, saturated)``: F_k (N) then the fields of
        :class:`Certificate` in their order, vectors as 3-tuples. Raises
        :class:`InvalidStateError` if the force is not finite. Built by
        :func:`discrete_step` whenever ``model``, ``gains`` or ``max_thrust`` is set.
    force_from : callable
        ``force_from(b, v, d0, d1, d2) -> ForceCommand``: the same numbers in a
        :class:`ForceCommand`; same as :meth:`force` on plain 3-sequences, the inputs
        assumed checked.
    """

    preview_points = 3
    _step = staticmethod(discrete_step)

    def __init__(self, model: VehicleModel, gains: DiscreteGains, max_thrust: float = 0.0,
                 max_tilt: float = 0.0):
        super().__init__(model, gains, max_thrust, max_tilt)

    def force(self, state: State, preview: Preview) -> ForceCommand:
        """Compute F_k from (b_k, v_k) and b^d at t_k, t_{k+1}, t_{k+2}.

        Raises
        ------
        PreviewError
            If the preview has fewer than 3 points or another step than the model's Δt.
        InvalidStateError
            If the result is not finite (a state far outside any flight envelope).
        """
        preview.require(3)
        if preview.dt != self._model.dt:
            raise PreviewError(
                f'preview step {preview.dt!r} s differs from the model Δt {self._model.dt!r} s')
        p0, p1, p2 = preview.points[0], preview.points[1], preview.points[2]
        return self.force_from(state.position, state.velocity,
                               p0.position, p1.position, p2.position)
