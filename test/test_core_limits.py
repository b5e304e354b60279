"""Output limits of the laws: max_thrust and the tilt limit (core.discrete.output_limit)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dftc_ros.core.continuous import ContinuousGains, SampledContinuousFTSLaw
from dftc_ros.core.discrete import DiscreteFTSLaw, DiscreteGains, output_limit
from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.model import VehicleModel
from dftc_ros.core.params import CONTROLLER

forces = st.tuples(*(st.floats(-500.0, 500.0) for _ in range(3)))
gravities = st.sampled_from([(0.0, 0.0, -9.81), (0.0, 0.0, 9.81), (1.0, -2.0, -9.0)])
tilts = st.floats(0.5, 89.5)


def split(force, gravity):
    """(component along up = -g/|g|, horizontal magnitude) of a force."""
    g = math.sqrt(sum(c * c for c in gravity))
    up = [-c / g for c in gravity]
    along = sum(f * u for f, u in zip(force, up))
    horizontal = [f - along * u for f, u in zip(force, up)]
    return along, math.sqrt(sum(c * c for c in horizontal))


@settings(max_examples=300, deadline=None)
@given(forces, gravities, tilts)
def test_tilt_limit_keeps_the_part_against_gravity_and_caps_the_tilt(force, gravity, tilt):
    fx, fy, fz, clipped = output_limit(0.0, tilt, gravity)(*force)
    along, horizontal = split(force, gravity)
    new_along, new_horizontal = split((fx, fy, fz), gravity)
    if along <= 0.0:  # nothing against gravity: no thrust within the cone can fly it
        assert (fx, fy, fz) == (0.0, 0.0, 0.0)
        assert clipped == any(force)
        return
    assert new_along == pytest.approx(along, rel=1e-12, abs=1e-9)
    limit = along * math.tan(math.radians(tilt))
    assert new_horizontal <= limit * (1 + 1e-9) + 1e-9
    if horizontal <= limit:
        assert (fx, fy, fz) == force and not clipped
    else:
        assert clipped and new_horizontal == pytest.approx(limit, rel=1e-9, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(forces, gravities, tilts, st.floats(1.0, 100.0))
def test_thrust_limit_after_the_tilt_limit_keeps_both(force, gravity, tilt, max_thrust):
    fx, fy, fz, clipped = output_limit(max_thrust, tilt, gravity)(*force)
    assert math.sqrt(fx * fx + fy * fy + fz * fz) <= max_thrust * (1 + 1e-12)
    along, horizontal = split((fx, fy, fz), gravity)
    assert horizontal <= max(along, 0.0) * math.tan(math.radians(tilt)) * (1 + 1e-9) + 1e-9
    assert clipped or (fx, fy, fz) == force


def test_no_limit_is_no_function_and_thrust_alone_is_saturate():
    assert output_limit(0.0, 0.0, (0.0, 0.0, -9.81)) is None
    assert output_limit(10.0, 0.0, (0.0, 0.0, -9.81))(30.0, 0.0, 40.0) == (6.0, 0.0, 8.0, True)


MODEL = VehicleModel(4.0, 0.01, (0.0, 0.0, -9.81))
STATES = [((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.6, 0.0), (0.012, 0.6, 0.004),
           (0.025, 0.6, 0.008)),
          ((3.0, -2.0, 1.0), (1.0, 1.0, -1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))]


@pytest.mark.parametrize('make', [
    lambda **kw: DiscreteFTSLaw(MODEL, DiscreteGains(), **kw),
    lambda **kw: SampledContinuousFTSLaw(MODEL, ContinuousGains(), **kw)])
@pytest.mark.parametrize('inputs', STATES)
def test_a_law_with_a_tilt_limit_is_the_free_law_then_the_limit(make, inputs):
    free = make().force_tuple(*inputs)
    limited = make(max_thrust=60.0, max_tilt=20.0)
    ours = limited.force_tuple(*inputs)
    fx, fy, fz, clipped = output_limit(60.0, 20.0, MODEL.gravity)(*free[0])
    assert ours[0] == (fx, fy, fz) and ours[7] == clipped
    assert ours[1:7] == free[1:7]  # the certificate's values are the free law's
    assert limited.force_from(*inputs).certificate.saturated == clipped
    limited.max_tilt = 0.0  # the setter rebuilds the step functions
    assert limited.force_tuple(*inputs)[0] == make(max_thrust=60.0).force_tuple(*inputs)[0]


def test_tilt_limit_needs_gravity_and_an_angle_below_90():
    with pytest.raises(InvalidParameterError, match='max_tilt needs a nonzero gravity'):
        DiscreteFTSLaw(VehicleModel(4.0, 0.01, (0.0, 0.0, 0.0)), DiscreteGains(), max_tilt=30.0)
    for bad in (90.0, -1.0, float('nan')):
        with pytest.raises(InvalidParameterError, match='max_tilt'):
            CONTROLLER['max_tilt'].check(bad)
