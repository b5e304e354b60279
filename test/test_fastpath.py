"""The fast paths of the laws (force_tuple, force_from) against the paper's form in numpy.

``dftc_ros.core.reference`` writes eqs. (16), (26), (27) and the sampled continuous law as the
paper prints them; the laws of ``discrete`` and ``continuous`` rearrange eq. (27) and run on
plain floats with precomputed constants. Both must give the same F_k to 1e-12 relative
(‖ΔF‖ ≤ 1e-12 ‖F‖) wherever the paper's form is defined.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dftc_ros.core import reference
from dftc_ros.core.certificate import Certificate, ForceCommand
from dftc_ros.core.continuous import ContinuousGains, SampledContinuousFTSLaw
from dftc_ros.core.discrete import DiscreteFTSLaw, DiscreteGains, command
from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.model import VehicleModel

RTOL = 1e-12

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
unit_vector = st.tuples(finite, finite, finite)


@st.composite
def spd_matrices(draw):
    """A random SPD 3×3 gain, row-major 9-tuple: A Aᵀ + c I, or a positive diagonal.

    The laws take a shorter path for a diagonal gain (the paper's P = 4 I, P_r = 5 I).
    """
    shift = draw(st.floats(0.05, 5.0))
    if draw(st.booleans()):
        return tuple(float(x) for x in np.diag([shift + x * x for x in draw(unit_vector)]).ravel())
    a = np.array(draw(st.lists(finite, min_size=9, max_size=9))).reshape(3, 3)
    return tuple(float(x) for x in (a @ a.T + shift * np.eye(3)).ravel())


@st.composite
def cases(draw):
    """(model, P, β, κ, p, b, v, d0, d1, d2) with errors of 1 mm to 10 m (regular points)."""
    model = VehicleModel(draw(st.floats(0.1, 20.0)),
                         draw(st.sampled_from((0.001, 0.01, 0.05, 0.1, 0.5))),
                         draw(st.sampled_from(((0.0, 0.0, 9.81), (0.0, 0.0, -9.81)))))
    P = draw(spd_matrices())
    beta, kappa = draw(st.floats(1e-3, 2.0)), draw(st.floats(1e-3, 2.0))
    p = draw(st.floats(1.05, 1.95))
    scale = 10.0 ** draw(st.floats(-3.0, 1.0))
    vectors = [tuple(scale * x for x in draw(unit_vector)) for _ in range(5)]
    b, v, d0, d1, d2 = vectors
    return model, P, beta, kappa, p, b, v, d0, d1, d2


def assert_same_force(ours, ref):
    ours, ref = np.asarray(ours, dtype=float), np.asarray(ref, dtype=float)
    assert np.all(np.isfinite(ref))
    assert np.linalg.norm(ours - ref) <= RTOL * np.linalg.norm(ref)


def regular(*vectors):
    """True when no error vector is (nearly) zero, where the paper's form is singular."""
    return all(np.linalg.norm(x) > 1e-4 for x in vectors)


@settings(max_examples=300, deadline=None)
@given(cases())
def test_discrete_force_equals_the_papers_eq_27(case):
    model, P, beta, kappa, p, b, v, d0, d1, d2 = case
    gains = DiscreteGains(P, beta, kappa, p)
    law = DiscreteFTSLaw(model, gains)
    e0 = np.subtract(b, d0)
    e1 = np.add(b, model.dt * np.asarray(v)) - d1
    lvec = reference.surface(e0, e1, P, beta, p)
    if not regular(e0, e1, lvec):
        return
    ref = reference.discrete_force(model, gains, b, v, d0, d1, d2)
    result = law.force_tuple(b, v, d0, d1, d2)
    assert_same_force(result[0], ref)
    assert law.force_from(b, v, d0, d1, d2).force == result[0]
    # the certificate: l_k of eq. (16) and 𝒱_{k+1} = 𝓛² 𝒱_k of eqs. (29)-(30)
    surface, lyapunov, lyapunov_next = result[3], result[5], result[6]
    np.testing.assert_allclose(surface, lvec, rtol=RTOL, atol=RTOL * np.linalg.norm(lvec))
    contraction = reference.surface_contraction(lvec, kappa, p)
    np.testing.assert_allclose(lyapunov, 0.5 * lvec @ lvec, rtol=RTOL)
    np.testing.assert_allclose(lyapunov_next, contraction ** 2 * lyapunov, rtol=RTOL)


@settings(max_examples=300, deadline=None)
@given(cases())
def test_continuous_force_equals_the_numpy_form(case):
    model, P, _, kappa, p, b, v, bd, vd, ad = case
    gains = ContinuousGains(P, kappa, p)
    law = SampledContinuousFTSLaw(model, gains)
    result = law.force_tuple(b, v, bd, vd, ad)
    if not regular(np.subtract(b, bd), result[3]):    # b̃ = 0 or s = 0: the numpy form is nan
        return
    ref = reference.continuous_force(model, gains, b, v, bd, vd, ad)
    assert_same_force(result[0], ref)
    assert law.force_from(b, v, bd, vd, ad).force == result[0]


@pytest.mark.parametrize('law_class, gains', [
    (DiscreteFTSLaw, DiscreteGains((4.0, 5.0, 6.0), 0.01, 0.009, 1.2)),
    (SampledContinuousFTSLaw, ContinuousGains((5.0,), 0.8, 1.3)),
], ids=['discrete', 'continuous'])
def test_force_from_is_force_tuple_in_a_command(law_class, gains):
    model = VehicleModel(4.0, 0.02, (0.0, 0.0, 9.81))
    rng = np.random.default_rng(7)
    inputs = [[tuple(float(x) for x in rng.uniform(-2.0, 2.0, 3)) for _ in range(5)]
              for _ in range(200)]
    free = law_class(model, gains)
    limit = float(np.median([free.force_from(*args).thrust for args in inputs]))
    law = law_class(model, gains, limit)
    clipped = 0
    for args in inputs:
        force, *fields = law.force_tuple(*args)
        built = ForceCommand(force, Certificate(*fields))
        fast = law.force_from(*args)
        assert fast == built
        assert repr(fast) == repr(built)
        assert hash(fast) == hash(built)
        clipped += fast.certificate.saturated
        assert fast.thrust <= limit * (1.0 + 1e-15)
    assert 50 < clipped < 150  # both branches of the inlined saturation ran


def test_command_is_frozen_and_skips_nothing():
    # command() writes __dict__ directly: that is only right while these hold.
    for cls in (Certificate, ForceCommand):
        assert not hasattr(cls, '__post_init__')
        assert not hasattr(cls, '__slots__')
        assert cls.__dataclass_params__.frozen
    fields = [f.name for f in dataclasses.fields(Certificate)]
    values = ((1.0, 2.0, 3.0), (4.0, 5.0, 6.0), (7.0, 8.0, 9.0), 1.0, 2.0, 3.0, True)
    built = command((0.5, 0.5, 0.5), *values)
    assert [getattr(built.certificate, name) for name in fields] == list(values)
    assert built == ForceCommand((0.5, 0.5, 0.5), Certificate(*values))
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.certificate.lyapunov = 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        built.force = (0.0, 0.0, 0.0)


@pytest.mark.parametrize('law_class, gains_class', [
    (DiscreteFTSLaw, DiscreteGains), (SampledContinuousFTSLaw, ContinuousGains)])
def test_setting_model_gains_or_limit_refreshes_the_step_constants(law_class, gains_class):
    args = ((1.0, 0.0, 0.0), (0.1, 0.2, 0.0), (0.0, 0.6, 0.0), (0.01, 0.6, 0.004),
            (0.02, 0.599, 0.008))
    law = law_class(VehicleModel(), gains_class())
    model, gains = VehicleModel(2.0, 0.05, (0.0, 0.0, 9.81)), gains_class(p=1.5)
    law.model, law.gains, law.max_thrust = model, gains, 20.0
    assert law.force_from(*args) == law_class(model, gains, 20.0).force_from(*args)
    with pytest.raises(InvalidParameterError, match='max_thrust'):
        law.max_thrust = -1.0


@pytest.mark.parametrize('law', [DiscreteFTSLaw(VehicleModel(), DiscreteGains()),
                                 SampledContinuousFTSLaw(VehicleModel(), ContinuousGains())],
                         ids=['discrete', 'continuous'])
def test_a_non_finite_force_is_refused_by_the_fast_path(law):
    with pytest.raises(InvalidStateError, match='non-finite force'):
        law.force_tuple((1.0, 0.0, 0.0), (1e308, 0.0, 0.0), (0.0, 0.0, 0.0),
                        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
