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
The identities the stability proofs rest on, on random states, gains and Δt (hypothesis).

- eqs. (17), (21)-(23): on b̃_{k+1} = 𝓑 b̃_k, V_{k+1} - V_k = -γ_k V_k^{1/p};
- eqs. (29)-(33): law + LGVI plant give l_{k+1} = 𝓛 l_k and 𝒱_{k+1} - 𝒱_k = -λ_k 𝒱_k^{1/p};
- eq. (27): the guarded rearranged form of ``core.laws`` equals the printed form of the
  oracle (test/paper_form.py), and both solve eq. (34);
- both laws equal the oracle to 1e-12 (relative to the force).

Tolerances are relative to the size of the terms that are added (rounding is relative to
them, not to a result that may cancel). Every check here still passed with TOL = 1e-15 on
2000 examples each, so TOL = 1e-11 leaves a margin of 10⁴; a wrong sign, exponent or v^d
misses by more than 10⁻³ relative (test_core_sensitivity.py runs the one-step check on such
mutants).
"""

from dftc_ros.core.laws import (
    ContinuousGains,
    DiscreteFTSLaw,
    DiscreteGains,
    SampledContinuousFTSLaw,
)
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.plant import LGVIPlant
from dftc_ros.core.trajectory import ReferencePoint
from hypothesis import assume, given, settings
from hypothesis import strategies as st
import numpy as np
import paper_form as ref
from paper_form import (
    continuous_gains,
    discrete_gains,
    exponents,
    gains_scale,
    models,
    spd_matrices,
    vectors,
)
import pytest

EXAMPLES = settings(max_examples=150, deadline=None)
TOL = 1e-11


def discrete(law, b, v, d0, d1, d2):
    """Return the discrete law's output for b_k, v_k and b^d at t_k, t_{k+1}, t_{k+2}."""
    return law.force(b, v, tuple(ReferencePoint(np.asarray(d, dtype=float))
                                 for d in (d0, d1, d2)))


def continuous(law, b, v, bd, vd, ad):
    """Return the continuous law's output for b, v and b_d, v_d, a_d at t_k."""
    point = ReferencePoint(*(np.asarray(x, dtype=float) for x in (bd, vd, ad)))
    return law.force(b, v, (point,))


points = st.tuples(*[st.floats(-10.0, 10.0)] * 3)


def quadratic(P, x) -> float:
    return float(np.asarray(x) @ np.asarray(P).reshape(3, 3) @ np.asarray(x))


# eqs. (17), (21), (22), (23) ---------------------------------------------------------------

@EXAMPLES
@given(error=vectors(), P=spd_matrices(), beta=gains_scale, p=exponents)
def test_lyapunov_decrease_on_the_position_manifold(error, P, beta, p):
    r = 1.0 - 1.0 / p
    e0 = np.array(error)
    s = quadratic(P, e0) ** r                                 # (b̃_kᵀPb̃_k)^{1-1/p}
    contraction = (s - beta) / (s + beta)                     # 𝓑, eq. (17)
    np.testing.assert_allclose(ref.position_contraction(e0, P, beta, p), contraction,
                               rtol=1e-14, atol=1e-15)
    e1 = contraction * e0                                     # b̃_{k+1} = 𝓑 b̃_k
    v0, v1 = 0.5 * quadratic(P, e0), 0.5 * quadratic(P, e1)   # eq. (5)
    gamma = 4 * beta * 2 ** r * v0 ** (2 * r) / ((2 * v0) ** r + beta) ** 2   # eq. (23)
    np.testing.assert_allclose(ref.decrease_rate(v0, beta, p), gamma, rtol=1e-14)
    # eq. (22); V_{k+1} - V_k cancels when 𝓑² ≈ 1, so the tolerance is relative to V_k
    assert abs((v1 - v0) - (-gamma * v0 ** (1.0 / p))) <= TOL * v0
    # eq. (21), the form before γ_k is introduced
    eq21 = -0.5 * beta * quadratic(P, e1 + e0) / s
    assert abs((v1 - v0) - eq21) <= TOL * v0
    # eq. (19): the manifold is l_k = 0 of eq. (16)
    lvec = ref.surface(e0, e1, P, beta, p)
    assert np.linalg.norm(lvec) <= TOL * (1.0 + beta / s) * np.linalg.norm(e0)
    # the bound below eq. (23) that makes V decrease strictly
    assert 0.0 < gamma < 4 * beta / 2 ** r


# eqs. (29)-(33): one closed-loop step of law + plant ---------------------------------------

def closed_loop_step(law, plant, b, v, d0, d1, d2, d3):
    """Certificates at k and k+1 and the states, for one step of law + LGVI plant."""
    now = discrete(law, b, v, d0, d1, d2)
    following = plant.step(State(b, v), now.force)
    after = discrete(law, following.position, following.velocity, d1, d2, d3)
    return now, after, following


@EXAMPLES
@given(model=models, gains=discrete_gains, b=points, d=st.tuples(points, vectors(1e-3, 1.0),
       vectors(1e-3, 1.0), vectors(1e-3, 1.0)), v=vectors(1e-3, 10.0))
def test_closed_loop_surface_contracts_by_eq30(model, gains, b, d, v):
    # Reference points: b^d_k anywhere, then steps of up to 1 m per sample.
    d0 = np.array(d[0])
    d1, d2, d3 = d0 + d[1], d0 + d[1] + d[2], d0 + d[1] + d[2] + d[3]
    # Eq. (16) is singular at b̃_k = 0 (the proofs assume b̃_k ≠ 0); that point is tested in
    # test_core_validation.py.
    assume(np.linalg.norm(np.array(b) - d0) > 1e-6)
    law, plant = DiscreteFTSLaw(model, gains), LGVIPlant(model)
    now, after, _ = closed_loop_step(law, plant, b, v, tuple(d0), tuple(d1), tuple(d2),
                                     tuple(d3))
    l0, l1 = np.array(now.surface), np.array(after.surface)
    r = 1.0 - 1.0 / gains.p
    ll = float(l0 @ l0) ** r
    contraction = (ll - gains.kappa) / (ll + gains.kappa)     # 𝓛, eq. (30)
    # rounding: b_{k+1}, b^d are O(size), scaled by 1 + β/(b̃ᵀPb̃)^{1-1/p} in l
    e1, e2 = np.array(after.position_error), np.array(b) + model.dt * np.array(v)
    size = max(np.abs(np.concatenate([b, d0, d1, d2, d3, e2])).max(), np.linalg.norm(l0))
    gain1 = 1.0 + gains.beta / max(quadratic(gains.P, e1), 1e-300) ** r
    gain0 = 1.0 + gains.beta / max(quadratic(gains.P, now.position_error),
                                   1e-300) ** r
    tol = TOL * size * (gain0 + gain1)
    assume(np.linalg.norm(l0) > 1e3 * tol)                    # else the check says nothing
    assert np.linalg.norm(l1 - contraction * l0) <= tol       # eq. (29)
    # eqs. (32)-(33): 𝒱_{k+1} - 𝒱_k = -λ_k 𝒱_k^{1/p}
    v0, v1 = now.lyapunov, after.lyapunov
    lam = ref.decrease_rate(v0, gains.kappa, gains.p)
    assert abs((v1 - v0) + lam * v0 ** (1.0 / gains.p)) <= 4 * tol * np.linalg.norm(l0)
    # the law's own prediction of 𝒱_{k+1} (its certificate) is the same number
    assert abs(now.lyapunov_next - v1) <= 4 * tol * np.linalg.norm(l0)


@EXAMPLES
@given(model=models, gains=discrete_gains, b=points, v=vectors(1e-3, 10.0),
       d=st.tuples(points, points, points))
def test_certificate_is_eq16_of_the_reference(model, gains, b, v, d):
    cert = discrete(DiscreteFTSLaw(model, gains), b, v, *d)
    e0 = np.array(b) - np.array(d[0])                          # eq. (3)
    e1 = np.array(b) + model.dt * np.array(v) - np.array(d[1])  # eq. (4)
    assume(np.linalg.norm(e0) > 1e-6)
    np.testing.assert_array_equal(cert.position_error, e0)
    lvec = ref.surface(e0, e1, gains.P, gains.beta, gains.p)
    size = (1.0 + gains.beta / quadratic(gains.P, e0) ** (1 - 1 / gains.p)) * 30.0
    np.testing.assert_allclose(cert.surface, lvec, rtol=0, atol=TOL * size)
    np.testing.assert_allclose(np.array(cert.velocity_error) * model.dt, e1 - e0, rtol=0,
                               atol=TOL * 30.0)
    np.testing.assert_allclose(cert.position_lyapunov, 0.5 * quadratic(gains.P, e0),
                               rtol=1e-13)
    np.testing.assert_allclose(cert.lyapunov, 0.5 * float(lvec @ lvec), rtol=1e-12,
                               atol=2.0 * TOL * size * np.linalg.norm(lvec))


# eq. (27) in both forms, and eq. (34) ------------------------------------------------------

def eq34_residual(e0, e1, e2, dt, P, beta, kappa, p):
    """
    LHS - RHS of eq. (34) from b̃_k, b̃_{k+1}, b̃_{k+2}, with the scale of its rounding.

    Returns the residual, the largest term added in it, and the factor by which an error
    in b̃_{k+2} reaches the residual, (1 + κ/(lᵀl)^{1-1/p}) (1 + β/(b̃_{k+1}ᵀPb̃_{k+1})^{1-1/p}).
    """
    r = 1.0 - 1.0 / p
    w0, w1 = (e1 - e0) / dt, (e2 - e1) / dt                   # ṽ_k, ṽ_{k+1}
    s0, s1 = quadratic(P, e0) ** r, quadratic(P, e1) ** r
    lvec = w0 * dt + beta * (e1 + e0) / s0                    # eq. (16)
    k_l = kappa / float(lvec @ lvec) ** r
    lhs = (w1 - w0) * dt + beta * ((e2 + e1) / s1 - (e1 + e0) / s0)
    rhs = -k_l * ((w1 + w0) * dt + beta * ((e2 + e1) / s1 + (e1 + e0) / s0))
    terms = (1 + k_l) * (np.abs(w1 * dt) + np.abs(w0 * dt)
                         + beta * (np.abs(e2 + e1) / s1 + np.abs(e1 + e0) / s0))
    return lhs - rhs, terms.max(), (1 + k_l) * (1 + beta / s1)


@EXAMPLES
@given(model=models, gains=discrete_gains, b=points, v=vectors(1e-3, 10.0),
       d=st.tuples(points, vectors(1e-3, 1.0), vectors(1e-3, 1.0)))
def test_rearranged_eq27_is_the_printed_eq27_and_solves_eq34(model, gains, b, v, d):
    d0 = np.array(d[0])
    d1, d2 = d0 + d[1], d0 + d[1] + d[2]
    b, v = np.array(b), np.array(v)
    dt, m, g = model.dt, model.mass, np.array(model.gravity)
    e0, e1 = b - d0, b + dt * v - d1
    assume(np.linalg.norm(e0) > 1e-6 and np.linalg.norm(e1) > 1e-6)
    force = discrete(DiscreteFTSLaw(model, gains), b, v, d0, d1, d2).force
    # ṽ_{k+1} that the law's force produces through eq. (4)
    v1 = v + dt * (g + force / m)
    fast = v1 - (d2 - d1) / dt
    lvec = ref.surface(e0, e1, gains.P, gains.beta, gains.p)
    printed = ref.velocity_error_next(e0, e1, lvec, gains.P, gains.beta, gains.kappa,
                                      gains.p, dt)
    # rounding of v_{k+1} and v^d_{k+1} (fast), and of l_k and b̃_{k+1} in eq. (27) (printed)
    size = (np.abs(v) + np.abs(v1) + dt * np.abs(g) + np.abs(d2 - d1) / dt
            + (np.abs(lvec) + np.abs(e1)) / dt).max()
    np.testing.assert_allclose(fast, printed, rtol=0, atol=TOL * size)
    for w1 in (fast, printed):
        residual, terms, gain = eq34_residual(e0, e1, e1 + w1 * dt, dt, gains.P, gains.beta,
                                              gains.kappa, gains.p)
        assert np.all(np.abs(residual) <= TOL * (terms + gain * size * dt))


# the laws against the oracle ---------------------------------------------------------

def assert_same_force(fast, slow, scale):
    fast, slow = np.asarray(fast), np.asarray(slow)
    assert np.all(np.isfinite(slow))
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-12 * scale)


@EXAMPLES
@given(model=models, gains=discrete_gains, b=points, v=vectors(1e-3, 10.0),
       d=st.tuples(points, points, points))
def test_discrete_force_equals_reference(model, gains, b, v, d):
    e0 = np.array(b) - np.array(d[0])
    e1 = np.array(b) + model.dt * np.array(v) - np.array(d[1])
    assume(np.linalg.norm(e0) > 1e-6 and np.linalg.norm(e1) > 1e-6)
    fast = discrete(DiscreteFTSLaw(model, gains), b, v, *d).force
    slow = ref.discrete_force(model, gains, b, v, *d)
    assert isinstance(slow, np.ndarray)
    assert_same_force(fast, slow, np.linalg.norm(slow))


@EXAMPLES
@given(model=models, gains=continuous_gains, b=points, bd=points, v=vectors(1e-3, 10.0),
       vd=vectors(1e-3, 10.0), ad=vectors(1e-3, 50.0))
def test_continuous_force_equals_reference(model, gains, b, bd, v, vd, ad):
    assume(np.linalg.norm(np.array(b) - np.array(bd)) > 1e-3)
    fast = continuous(SampledContinuousFTSLaw(model, gains), b, v, bd, vd, ad).force
    slow = ref.continuous_force(model, gains, b, v, bd, vd, ad)
    assert isinstance(slow, np.ndarray)
    assert_same_force(fast, slow, np.linalg.norm(slow))


@pytest.mark.parametrize('law_of', [
    lambda m: DiscreteFTSLaw(m, DiscreteGains(beta=np.array([0.01, 0.02, 0.03]))),
    lambda m: SampledContinuousFTSLaw(m, ContinuousGains()),
])
def test_one_state_with_masses_or_gains_per_vehicle_is_that_many_vehicles(law_of):
    # a state (3,) with per-vehicle parameters (N,) is N vehicles in that state, as numpy
    # broadcasts (..., 3) arrays; the component-first arithmetic broadcast it per x, y, z
    law = law_of(VehicleModel(mass=np.array([1.0, 1.5, 2.0]), dt=0.01))
    preview = tuple(ReferencePoint(np.array([0.1, 0.2, 0.3])) for _ in range(3))
    b, v = np.array([1.0, 0.0, 0.5]), np.array([0.0, 0.2, 0.0])
    one = law.step(b, v, preview)
    many = law.step(np.tile(b, (3, 1)), np.tile(v, (3, 1)), preview)
    assert one.force.shape == (3, 3)
    for name, value in many._asdict().items():   # what does not depend on them broadcasts
        np.testing.assert_array_equal(np.broadcast_to(getattr(one, name), value.shape), value,
                                      err_msg=name)


SCALES = np.array([1.0, 1.5, 2.0, 2.5])   # four vehicles: not the three components


@pytest.mark.parametrize('law_of, gains_of', [
    (lambda m, x: DiscreteFTSLaw(m, DiscreteGains(beta=0.01 * x)),
     lambda x: DiscreteGains(beta=0.01 * x)),
    (lambda m, x: DiscreteFTSLaw(m, DiscreteGains(P=x[:, None, None] * np.eye(3))),
     lambda x: DiscreteGains(P=x * np.eye(3))),
    (lambda m, x: SampledContinuousFTSLaw(m, ContinuousGains(kappa_t=x)),
     lambda x: ContinuousGains(kappa_t=x)),
], ids=['beta', 'P', 'kappa_t'])
def test_one_state_with_only_gains_per_vehicle_is_each_vehicles_own_law(law_of, gains_of):
    # one mass, one gain per vehicle (N = 4): vehicle i is the one-vehicle law of gain i
    model = VehicleModel(mass=1.2, dt=0.01)
    preview = tuple(ReferencePoint(np.array([0.1, 0.2, 0.3])) for _ in range(3))
    b, v = np.array([1.0, 0.0, 0.5]), np.array([0.0, 0.2, 0.0])
    many = law_of(model, SCALES).step(b, v, preview)
    assert many.force.shape == (4, 3)
    for i, x in enumerate(SCALES):
        alone = type(law_of(model, SCALES))(model, gains_of(x)).step(b, v, preview)
        np.testing.assert_allclose(many.force[i], alone.force, rtol=1e-12, atol=1e-12,
                                   err_msg=f'vehicle {i}')
        lyapunov = np.broadcast_to(many.lyapunov, (4,))   # 𝒱 needs no κ: it broadcasts
        np.testing.assert_allclose(lyapunov[i], alone.lyapunov, rtol=1e-12, atol=0.0)


@EXAMPLES
@given(model=models, gains=discrete_gains, b=points, v=vectors(1e-3, 10.0),
       d=st.tuples(points, points, points))
def test_a_batch_of_one_vehicle_is_that_vehicle(model, gains, b, v, d):
    # the law on (1, 3) arrays is the law on (3,) arrays, bit for bit
    law = DiscreteFTSLaw(model, gains)
    one = discrete(law, b, v, *d)
    preview = tuple(ReferencePoint(np.asarray(x, dtype=float)) for x in d)
    batch = law.step(np.array([b, b]), np.array([v, v]), preview)
    for name, value in one._asdict().items():
        np.testing.assert_array_equal(getattr(batch, name)[1], value, err_msg=name)
