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
The test oracle: the paper's equations as printed, and the hypothesis strategies of the tests.

``dftc_ros.core.laws`` evaluates eq. (27) in a rearranged form that stays finite at l_k = 0.
This module writes the same law the way the paper prints it, eq. by eq., on numpy arrays,
with no rearrangement and no guard: the second copy that STYLE habit 11 allows, as the
oracle, in test/ only. test_core_identities.py holds the laws against it.

Because it is the paper's form, it is undefined where the paper's is: at b̃_k = 0, b̃_{k+1} = 0
or l_k = 0 a denominator vanishes and the result is ``inf`` or ``nan`` (numpy's warnings are
silenced). Use ``dftc_ros.core.laws`` for control; use this module to check it where the
equations are regular. It does not clip the thrust.

Conventions as in the rest of the core (docs/model.md): vectors are world-frame 3-vectors;
``g`` is the gravity vector, so the paper's ``g e3`` is ``g = (0, 0, +9.81)``; the control force
is ``F = -φ`` with ``m v' = m g + F``.
"""

from __future__ import annotations

from dftc_ros.core.laws import ContinuousGains, DiscreteGains
from dftc_ros.core.model import VehicleModel
from hypothesis import assume
from hypothesis import strategies as st
import numpy as np


def gain_array(P) -> np.ndarray:
    """Unpack a gain stored as the row-major 9-tuple of ``gain_matrix`` into a 3×3 array."""
    return np.asarray(P, dtype=float).reshape(3, 3)


def quadratic(P: np.ndarray, x: np.ndarray) -> np.float64:
    """xᵀ P x (a numpy scalar, so that a division by zero gives inf, not an exception)."""
    return np.float64(x @ P @ x)


def position_contraction(position_error, P, beta: float, p: float) -> float:
    """
    𝓑(b̃_k) of eq. (17): ((b̃ᵀPb̃)^{1-1/p} - β) / ((b̃ᵀPb̃)^{1-1/p} + β).

    Parameters
    ----------
    position_error : array_like, shape (3,)
        b̃_k, m.
    P : array_like, shape (3, 3) or (9,)
        SPD gain of eq. (5).
    beta : float
        β > 0.
    p : float
        Exponent, 1 < p < 2.

    Returns
    -------
    float
        The factor with b̃_{k+1} = 𝓑 b̃_k on the manifold l_k = 0; in (-1, 1).

    """
    s = quadratic(gain_array(P), np.asarray(position_error, dtype=float)) ** (1.0 - 1.0 / p)
    return (s - beta) / (s + beta)


def decrease_rate(value: float, gain: float, p: float) -> float:
    """
    γ_k of eq. (23) (gain β, value V_k) or, the same formula, λ_k of eq. (33) (κ, 𝒱_k).

    γ_k = 4β · 2^{1-1/p} V_k^{2-2/p} / ((2V_k)^{1-1/p} + β)², so that eq. (22) reads
    V_{k+1} - V_k = -γ_k V_k^{1/p}.
    """
    r = 1.0 - 1.0 / p
    return 4.0 * gain * 2.0 ** r * value ** (2.0 * r) / ((2.0 * value) ** r + gain) ** 2


def surface(position_error, position_error_next, P, beta: float, p: float) -> np.ndarray:
    """
    l_k of eq. (16), m.

    l_k = ṽ_k Δt + β (b̃_{k+1} + b̃_k) / (b̃_kᵀ P b̃_k)^{1-1/p}, with ṽ_k Δt = b̃_{k+1} - b̃_k
    (Lemma 3.2).

    Parameters
    ----------
    position_error, position_error_next : array_like, shape (3,)
        b̃_k and b̃_{k+1}, m.
    P : array_like, shape (3, 3) or (9,)
        SPD gain of eq. (5).
    beta : float
        β > 0.
    p : float
        Exponent, 1 < p < 2.

    Returns
    -------
    numpy.ndarray, shape (3,)
        l_k; ``inf``/``nan`` at b̃_k = 0.

    """
    e0 = np.asarray(position_error, dtype=float)
    e1 = np.asarray(position_error_next, dtype=float)
    r = 1.0 - 1.0 / p
    with np.errstate(divide='ignore', invalid='ignore'):
        return (e1 - e0) + beta * (e1 + e0) / quadratic(gain_array(P), e0) ** r


def surface_contraction(surface_value, kappa: float, p: float) -> float:
    """𝓛 of eq. (30): ((l_kᵀl_k)^{1-1/p} - κ) / ((l_kᵀl_k)^{1-1/p} + κ)."""
    lvec = np.asarray(surface_value, dtype=float)
    s = np.float64(lvec @ lvec) ** (1.0 - 1.0 / p)
    return (s - kappa) / (s + kappa)


def velocity_error_next(position_error, position_error_next, surface_value, P,
                        beta: float, kappa: float, p: float, dt: float) -> np.ndarray:
    """
    ṽ_{k+1} of eq. (27), exactly as the paper prints it, m/s.

    ṽ_{k+1} = (1/Δt) [(1 + κ/(lᵀl)^{1-1/p}) (1 + β/(b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p})]^{-1}
              · { (1 - κ/(lᵀl)^{1-1/p}) ṽ_k Δt
                  - 2β/(b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p} (1 + κ/(lᵀl)^{1-1/p}) b̃_{k+1}
                  + β (b̃_{k+1} + b̃_k)/(b̃_kᵀPb̃_k)^{1-1/p} (1 - κ/(lᵀl)^{1-1/p}) }

    Parameters
    ----------
    position_error, position_error_next : array_like, shape (3,)
        b̃_k and b̃_{k+1}, m.
    surface_value : array_like, shape (3,)
        l_k of eq. (16), m.
    P : array_like, shape (3, 3) or (9,)
        SPD gain of eq. (5).
    beta, kappa : float
        β > 0, κ > 0.
    p : float
        Exponent, 1 < p < 2.
    dt : float
        Δt, s.

    Returns
    -------
    numpy.ndarray, shape (3,)
        ṽ_{k+1}; ``nan`` where l_k, b̃_k or b̃_{k+1} is zero.

    """
    e0 = np.asarray(position_error, dtype=float)
    e1 = np.asarray(position_error_next, dtype=float)
    lvec = np.asarray(surface_value, dtype=float)
    P = gain_array(P)
    r = 1.0 - 1.0 / p
    with np.errstate(divide='ignore', invalid='ignore'):
        k_l = kappa / np.float64(lvec @ lvec) ** r                 # κ / (l_kᵀl_k)^{1-1/p}
        b_1 = beta / quadratic(P, e1) ** r                    # β / (b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}
        b_0 = beta / quadratic(P, e0) ** r                    # β / (b̃_kᵀPb̃_k)^{1-1/p}
        v_dt = e1 - e0                                        # ṽ_k Δt
        brace = ((1.0 - k_l) * v_dt - 2.0 * b_1 * (1.0 + k_l) * e1
                 + b_0 * (e1 + e0) * (1.0 - k_l))
        return brace / ((1.0 + k_l) * (1.0 + b_1)) / dt


def discrete_force(model: VehicleModel, gains: DiscreteGains, b, v, d0, d1, d2) -> np.ndarray:
    """
    F_k = -φ_k of eq. (26) with ṽ_{k+1} of eq. (27), N, world frame.

    Parameters
    ----------
    model : VehicleModel
        m (kg), Δt (s), g (m/s², the paper's g e3).
    gains : DiscreteGains
        P, β, κ, p.
    b, v : array_like, shape (3,)
        b_k (m) and v_k (m/s).
    d0, d1, d2 : array_like, shape (3,)
        b^d_k, b^d_{k+1}, b^d_{k+2}, m.

    Returns
    -------
    numpy.ndarray, shape (3,)
        The force; not clipped.

    Notes
    -----
    Step by step as in Sec. III: b̃_k = b_k - b^d_k (eq. 3); b_{k+1} = b_k + Δt v_k and
    b̃_{k+1} = b_{k+1} - b^d_{k+1} (eq. 4); l_k (eq. 16); ṽ_{k+1} (eq. 27); the discrete
    desired velocity v^d_{k+1} = (b^d_{k+2} - b^d_{k+1})/Δt; then
    φ_k = (m/Δt)(v_k + Δt g - ṽ_{k+1} - v^d_{k+1}) (eq. 26) and F_k = -φ_k.

    """
    m, dt = model.mass, model.dt
    g = np.asarray(model.gravity, dtype=float)
    b, v = np.asarray(b, dtype=float), np.asarray(v, dtype=float)
    d0, d1, d2 = (np.asarray(d, dtype=float) for d in (d0, d1, d2))
    e0 = b - d0                                                   # eq. (3)
    e1 = b + dt * v - d1                                          # eq. (4)
    lvec = surface(e0, e1, gains.P, gains.beta, gains.p)          # eq. (16)
    w1 = velocity_error_next(e0, e1, lvec, gains.P, gains.beta, gains.kappa, gains.p, dt)
    vd1 = (d2 - d1) / dt                                          # v^d_{k+1}
    phi = m / dt * (v + dt * g - w1 - vd1)                        # eq. (26)
    return -phi


def continuous_force(model: VehicleModel, gains: ContinuousGains, b, v, bd, vd, ad
                     ) -> np.ndarray:
    """
    F of the sampled continuous FTS law at t_k (held over the step), N, world frame.

    Parameters
    ----------
    model : VehicleModel
        m (kg), g (m/s²).
    gains : ContinuousGains
        P_r, κ_t, p.
    b, v : array_like, shape (3,)
        b(t_k) (m) and v(t_k) (m/s).
    bd, vd, ad : array_like, shape (3,)
        The analytic b_d, v_d, a_d at t_k (m, m/s, m/s²).

    Returns
    -------
    numpy.ndarray, shape (3,)
        The force; not clipped. ``nan`` at b̃ = 0.

    Notes
    -----
    The reconstruction of docs/model.md: with w = b̃ᵀP_r b̃ and r = 1 - 1/p,
    s = ṽ + P_r b̃ w^{-r}; its derivative along the motion is
    ṡ = ṽ' + P_r ṽ w^{-r} - 2r w^{-r-1} (b̃ᵀP_r ṽ) P_r b̃. Imposing ṡ = -κ_t s (sᵀs)^{-r} on
    m ṽ' = m g + F - m a_d gives F = m (ṽ' + a_d - g).

    """
    m = model.mass
    g = np.asarray(model.gravity, dtype=float)
    P = gain_array(gains.P_r)
    r = 1.0 - 1.0 / gains.p
    e = np.asarray(b, dtype=float) - np.asarray(bd, dtype=float)    # b̃
    w_err = np.asarray(v, dtype=float) - np.asarray(vd, dtype=float)  # ṽ
    with np.errstate(divide='ignore', invalid='ignore'):
        w = quadratic(P, e)
        s = w_err + P @ e / w ** r
        sigma_dot = P @ w_err / w ** r - 2.0 * r * (e @ P @ w_err) * (P @ e) / w ** (r + 1.0)
        s_dot = -gains.kappa_t * s / np.float64(s @ s) ** r
        return m * (s_dot - sigma_dot + np.asarray(ad, dtype=float) - g)


# -- hypothesis strategies shared by the tests of the identities ------------------------------

def log_uniform(lo: float, hi: float):
    """Floats spread evenly over the decades between lo and hi."""
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda u: float(10.0 ** u))


@st.composite
def vectors(draw, lo: float = 1e-3, hi: float = 10.0):
    """Draw a 3-vector whose norm is log-uniform in [lo, hi] and whose direction is random."""
    direction = np.array(draw(st.tuples(*[st.floats(-1.0, 1.0)] * 3)))
    assume(np.linalg.norm(direction) > 0.1)
    return direction / np.linalg.norm(direction) * draw(log_uniform(lo, hi))


@st.composite
def spd_matrices(draw):
    """Draw a symmetric positive definite 3×3 gain, condition ≤ ~1e3."""
    a = np.array(draw(st.lists(st.floats(-2.0, 2.0), min_size=9, max_size=9))).reshape(3, 3)
    scale = draw(log_uniform(0.1, 10.0))
    matrix = scale * (a @ a.T + draw(st.floats(0.05, 2.0)) * np.eye(3))
    return 0.5 * (matrix + matrix.T)


exponents = st.floats(1.05, 1.95)
gains_scale = log_uniform(1e-3, 1.0)
steps = log_uniform(1e-3, 0.3)
models = st.builds(VehicleModel, mass=st.floats(0.1, 50.0), dt=steps,
                   gravity=st.tuples(*[st.floats(-15.0, 15.0)] * 3))
discrete_gains = st.builds(DiscreteGains, P=spd_matrices(), beta=gains_scale, kappa=gains_scale,
                           p=exponents)
continuous_gains = st.builds(ContinuousGains, P_r=spd_matrices(), kappa_t=gains_scale,
                             p=exponents)


def random_spd(rng, n, scale):
    """Return N full symmetric positive definite 3×3 matrices around ``scale``·I."""
    a = rng.uniform(-0.4, 0.4, (n, 3, 3))
    return scale * (np.eye(3) + 0.5 * (a + a.transpose(0, 2, 1))) + np.eye(3) * scale * 0.5
