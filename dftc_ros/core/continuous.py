"""The sampled continuous FTS law used for the comparison of Sec. IV-V (Table I).

Eq. (17) of the paper's ref. [9] is not given in the paper; this is the standard two-step
construction that the discrete law mirrors (docs/model.md, "The sampled continuous law"):

    s = ṽ + P_r b̃ / (b̃ᵀP_r b̃)^{1-1/p}                                  (sliding vector)
    ṡ = -κ_t s / (sᵀs)^{1-1/p}                                           (its FTS dynamics)

solved for the force of the continuous model m ṽ' = m g + F - m a_d (eq. 2 in the force
convention F = -φ), evaluated at t_k with the analytic v_d(t_k), a_d(t_k) and held over the
step (zero-order hold). Its Lyapunov value is 𝒱_k = ½ s_kᵀs_k.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import isfinite

from dftc_ros.core.certificate import Certificate, ForceCommand
from dftc_ros.core.discrete import DENOMINATOR_FLOOR, StepConstants, is_diagonal, output_limit
from dftc_ros.core.errors import InvalidStateError
from dftc_ros.core.model import Matrix, State, VehicleModel, gain_matrix
from dftc_ros.core.params import CONTROLLER
from dftc_ros.core.trajectory import Preview

_new = tuple.__new__


@dataclass(frozen=True)
class ContinuousGains:
    """Gains of the sampled continuous law: P_r (SPD), κ_t > 0, p ∈ (1, 2)."""

    P_r: Matrix = (5.0,)
    kappa_t: float = CONTROLLER['kappa_t'].default
    p: float = CONTROLLER['p'].default

    def __post_init__(self):
        object.__setattr__(self, 'P_r', gain_matrix('P_r', self.P_r))
        for name in ('kappa_t', 'p'):
            object.__setattr__(self, name, CONTROLLER[name].check(getattr(self, name)))


def continuous_step(model: VehicleModel, gains: ContinuousGains, max_thrust: float = 0.0,
                    max_tilt: float = 0.0, certified: bool = False):
    """The sampled continuous law as a function of (b, v, b_d, v_d, a_d) at t_k.

    The constants of the step (m, g, the entries of P_r, -(1 - 1/p), ...) are computed here
    once and read from closure cells by the returned function; whether P_r is diagonal and
    whether the output is limited (``discrete.output_limit``) are decided here too.

    Parameters
    ----------
    model : VehicleModel
        m (kg), Δt (s), gravity (m/s²).
    gains : ContinuousGains
        P_r, κ_t, p.
    max_thrust : float
        N; 0 means no limit.
    max_tilt : float
        Degrees; 0 means no limit (``discrete.output_limit``).
    certified : bool
        Return a :class:`ForceCommand` (as ``discrete.command`` builds it) instead of a tuple.

    Returns
    -------
    callable
        ``step(b, v, bd, vd, ad)``: ``SampledContinuousFTSLaw.force_tuple``, or with
        ``certified`` ``SampledContinuousFTSLaw.force_from``.
    """
    m, dt = model.mass, model.dt
    gx, gy, gz = model.gravity
    a, bb, c, d, e, f, gg, h, i = gains.P_r
    kappa_t = gains.kappa_t
    r = 1.0 - 1.0 / gains.p
    two_r, minus_r = 2.0 * r, -r
    floor_power = DENOMINATOR_FLOOR ** minus_r
    diagonal = is_diagonal(gains.P_r)
    limit = output_limit(max_thrust, max_tilt, model.gravity)

    def step(b, v, bd, vd, ad):
        bx, by, bz = b
        vx, vy, vz = v
        bdx, bdy, bdz = bd
        vdx, vdy, vdz = vd
        adx, ady, adz = ad
        ex, ey, ez = bx - bdx, by - bdy, bz - bdz                       # b̃
        wx, wy, wz = vx - vdx, vy - vdy, vz - vdz                       # ṽ
        if diagonal:    # the products with P_r's zeros, dropped, would add exact zeros
            px, py, pz = a * ex, e * ey, i * ez                          # P_r b̃
            qx, qy, qz = a * wx, e * wy, i * wz                          # P_r ṽ
        else:
            px, py, pz = (a * ex + bb * ey + c * ez, d * ex + e * ey + f * ez,
                          gg * ex + h * ey + i * ez)
            qx, qy, qz = (a * wx + bb * wy + c * wz, d * wx + e * wy + f * wz,
                          gg * wx + h * wy + i * wz)
        w = ex * px + ey * py + ez * pz                                  # b̃ᵀP_r b̃
        if w > 0.0:
            # (b̃ᵀP_r b̃)^{-(1-1/p)}
            wr = w ** minus_r if w > DENOMINATOR_FLOOR else floor_power
            cross = two_r * (ex * qx + ey * qy + ez * qz) / w            # 2r b̃ᵀP_r ṽ / w
        else:
            wr, cross = 0.0, 0.0                                         # b̃ = 0: σ = 0
        sx, sy, sz = wx + px * wr, wy + py * wr, wz + pz * wr            # s = ṽ + σ
        # σ' = P_r ṽ w^{-r} - 2r w^{-r-1} (b̃ᵀP_r ṽ) P_r b̃
        dx, dy, dz = wr * (qx - cross * px), wr * (qy - cross * py), wr * (qz - cross * pz)
        ss = sx * sx + sy * sy + sz * sz
        # ṡ = -κ_t s/(sᵀs)^r, as minus_k_s * s
        minus_k_s = -(kappa_t * ss ** minus_r) if ss > 0.0 else -0.0
        # ṽ' = ṡ - σ' ; v' = ṽ' + a_d ; F = m (v' - g)
        fx = m * (minus_k_s * sx - dx + adx - gx)
        fy = m * (minus_k_s * sy - dy + ady - gy)
        fz = m * (minus_k_s * sz - dz + adz - gz)
        if not (isfinite(fx) and isfinite(fy) and isfinite(fz)):
            raise InvalidStateError(
                f'continuous law gave a non-finite force ({fx}, {fy}, {fz}) for position {b}, '
                f'velocity {v}')
        clipped = False
        if limit is not None:                                   # max_thrust, max_tilt
            fx, fy, fz, clipped = limit(fx, fy, fz)
        lyap = 0.5 * ss
        if certified:                                                    # command(), inlined
            return _new(ForceCommand, ((fx, fy, fz), _new(Certificate, (
                (ex, ey, ez), (wx, wy, wz), (sx, sy, sz), 0.5 * w, lyap,
                lyap + dt * minus_k_s * ss, clipped))))
        return ((fx, fy, fz), (ex, ey, ez), (wx, wy, wz), (sx, sy, sz),
                0.5 * w, lyap, lyap + dt * minus_k_s * ss, clipped)

    return step


class SampledContinuousFTSLaw(StepConstants):
    """The continuous FTS law sampled at t_k and held for Δt; F_k world frame, N.

    Parameters
    ----------
    model : VehicleModel
        m (kg), Δt (s), gravity (m/s²).
    gains : ContinuousGains
        P_r, κ_t, p.
    max_thrust, max_tilt : float
        N and degrees; 0 means no limit (``discrete.output_limit``). A clipped force is
        flagged in the certificate.

    Attributes
    ----------
    force_tuple : callable
        ``force_tuple(b, v, bd, vd, ad) -> tuple``, the hot path: b_k (m) and v_k (m/s),
        world frame, assumed finite; b_d (m), v_d (m/s), a_d (m/s²) at t_k, each a
        3-sequence of float. Returns ``(force, position_error, velocity_error, surface,
        position_lyapunov, lyapunov, lyapunov_next, saturated)``: F_k (N) then the fields of
        :class:`Certificate` in their order, vectors as 3-tuples. Raises
        :class:`InvalidStateError` if the force is not finite. Built by
        :func:`continuous_step` whenever ``model``, ``gains`` or ``max_thrust`` is set.
    force_from : callable
        ``force_from(b, v, bd, vd, ad) -> ForceCommand``: the same numbers in a
        :class:`ForceCommand`; same as :meth:`force` on plain 3-sequences, the inputs
        assumed checked.
    """

    preview_points = 1
    _step = staticmethod(continuous_step)

    def __init__(self, model: VehicleModel, gains: ContinuousGains, max_thrust: float = 0.0,
                 max_tilt: float = 0.0):
        super().__init__(model, gains, max_thrust, max_tilt)

    def force(self, state: State, preview: Preview) -> ForceCommand:
        """Compute F_k from (b_k, v_k) and b_d, v_d, a_d at t_k."""
        preview.require(1)
        p0 = preview.points[0]
        return self.force_from(state.position, state.velocity,
                               p0.position, p0.velocity, p0.acceleration)
