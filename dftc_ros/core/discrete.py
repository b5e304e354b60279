"""The discrete-time FTS position tracking law of the paper, eqs. (16), (26), (27).

With the LGVI model of eq. (4) the closed loop satisfies l_{k+1} = 𝓛 l_k (eqs. 29-30) to
rounding, so 𝒱_k = ½ l_kᵀl_k never increases beyond float noise, whatever Δt is. That holds
only when the desired velocity is the discrete one, v^d_k = (b^d_{k+1} - b^d_k)/Δt, which is
why the law takes positions at t_k, t_{k+1}, t_{k+2} and no analytic velocity.

The arithmetic is on plain floats: for 3-vectors CPython floats are several times faster
than small numpy arrays (docs/benchmarks.md); ``dftc_ros.core.reference`` holds the same
equations in numpy as the cross-check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dftc_ros.core.certificate import Certificate, ForceCommand
from dftc_ros.core.errors import InvalidStateError, PreviewError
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


def saturate(fx: float, fy: float, fz: float, max_thrust: float):
    """Scale F to ‖F‖ ≤ max_thrust (0 = no limit); return (fx, fy, fz, clipped)."""
    if max_thrust > 0.0:
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm > max_thrust:
            scale = max_thrust / norm
            return fx * scale, fy * scale, fz * scale, True
    return fx, fy, fz, False


class DiscreteFTSLaw:
    """φ_k of Theorem 3.1, returned as the world-frame force F_k = -φ_k (docs/model.md).

    Parameters
    ----------
    model : VehicleModel
        m (kg), Δt (s), gravity (m/s²).
    gains : DiscreteGains
        P, β, κ, p.
    max_thrust : float
        N; 0 means no limit. A clipped force is flagged in the certificate.
    """

    preview_points = 3

    def __init__(self, model: VehicleModel, gains: DiscreteGains, max_thrust: float = 0.0):
        self.model = model
        self.gains = gains
        self.max_thrust = CONTROLLER['max_thrust'].check(max_thrust)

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
        if preview.dt != self.model.dt:
            raise PreviewError(
                f'preview step {preview.dt!r} s differs from the model Δt {self.model.dt!r} s')
        p0, p1, p2 = preview.points[0], preview.points[1], preview.points[2]
        return self.force_from(state.position, state.velocity,
                               p0.position, p1.position, p2.position)

    def force_from(self, b, v, d0, d1, d2) -> ForceCommand:
        """Same as :meth:`force` on plain 3-sequences; the inputs are assumed checked."""
        m, dt, g = self.model.mass, self.model.dt, self.model.gravity
        P, beta, kappa = self.gains.P, self.gains.beta, self.gains.kappa
        r = 1.0 - 1.0 / self.gains.p
        bx, by, bz = b
        vx, vy, vz = v
        # eq. (3): b̃_k = b_k - b^d_k
        e0x, e0y, e0z = bx - d0[0], by - d0[1], bz - d0[2]
        # eq. (4): b_{k+1} = b_k + Δt v_k is known at k, hence b̃_{k+1} = b_{k+1} - b^d_{k+1}
        e1x, e1y, e1z = bx + dt * vx - d1[0], by + dt * vy - d1[1], bz + dt * vz - d1[2]
        # Lemma 3.2: ṽ_k Δt = b̃_{k+1} - b̃_k
        wx, wy, wz = e1x - e0x, e1y - e0y, e1z - e0z
        v0 = 0.5 * quadratic_form(P, e0x, e0y, e0z)              # V_k, eq. (5)
        s0 = max((2.0 * v0) ** r, DENOMINATOR_FLOOR)             # (b̃_kᵀPb̃_k)^{1-1/p}
        s1 = quadratic_form(P, e1x, e1y, e1z) ** r               # (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}
        # eq. (16): l_k = ṽ_k Δt + β (b̃_{k+1} + b̃_k) / (b̃_kᵀPb̃_k)^{1-1/p}
        c0 = beta / s0
        lx, ly, lz = wx + c0 * (e1x + e0x), wy + c0 * (e1y + e0y), wz + c0 * (e1z + e0z)
        ll = lx * lx + ly * ly + lz * lz
        sl = ll ** r                                             # (l_kᵀl_k)^{1-1/p}
        L = (sl - kappa) / (sl + kappa)                          # 𝓛, eq. (30)
        # eq. (27), numerator and denominator divided by (1 + κ/(lᵀl)^{1-1/p}) and multiplied
        # by (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}: ṽ_{k+1}Δt = (s1 𝓛 l_k - 2β b̃_{k+1}) / (s1 + β).
        # The two forms are equal; this one is finite at l_k = 0 and b̃_{k+1} = 0.
        a1, a2 = s1 * L / (s1 + beta), 2.0 * beta / (s1 + beta)
        ux, uy, uz = a1 * lx - a2 * e1x, a1 * ly - a2 * e1y, a1 * lz - a2 * e1z
        # v_{k+1} = ṽ_{k+1} + v^d_{k+1}, v^d_{k+1} = (b^d_{k+2} - b^d_{k+1})/Δt
        nx = (ux + d2[0] - d1[0]) / dt
        ny = (uy + d2[1] - d1[1]) / dt
        nz = (uz + d2[2] - d1[2]) / dt
        # eq. (26) with F = -φ: m v_{k+1} = m v_k + Δt (m g + F_k)
        k = m / dt
        fx, fy, fz = k * (nx - vx) - m * g[0], k * (ny - vy) - m * g[1], k * (nz - vz) - m * g[2]
        if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(fz)):
            raise InvalidStateError(
                f'discrete law gave a non-finite force ({fx}, {fy}, {fz}) for position {b}, '
                f'velocity {v}')
        fx, fy, fz, clipped = saturate(fx, fy, fz, self.max_thrust)
        lyap = 0.5 * ll                                          # 𝒱_k, eq. (25)
        inv_dt = 1.0 / dt
        return ForceCommand((fx, fy, fz), Certificate(
            (e0x, e0y, e0z), (wx * inv_dt, wy * inv_dt, wz * inv_dt), (lx, ly, lz),
            v0, lyap, L * L * lyap, clipped))
