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

"""Output limits of the laws, the vertical first: least, most thrust, tilt (core.laws.Limits)."""

import math

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.laws import (
    ContinuousGains,
    DiscreteFTSLaw,
    DiscreteGains,
    law_from,
    Limits,
    SampledContinuousFTSLaw,
)
from dftc_ros.core.model import VehicleModel
from dftc_ros.core.params import CONTROLLER
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.core.trajectory import ReferencePoint
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest


def output_limit(max_thrust, max_tilt, gravity, min_thrust=0.0):
    """Return the limit as a function of one force: (fx, fy, fz, clipped)."""
    def limit(*force):
        f, clipped = Limits(max_thrust, max_tilt, min_thrust).apply(
            np.array(force, dtype=float), np.array(gravity, dtype=float))
        return (*f.tolist(), bool(clipped))
    return limit


# forces rounded to µN: a component of 1e-292 N squares to 0 and has no direction
forces = st.tuples(*(st.floats(-500.0, 500.0).map(lambda x: round(x, 6)) for _ in range(3)))
gravities = st.sampled_from([(0.0, 0.0, -9.81), (0.0, 0.0, 9.81), (1.0, -2.0, -9.0)])
tilts = st.one_of(st.just(0.0), st.floats(0.5, 89.5))


def split(force, gravity):
    """(component along up = -g/|g|, horizontal part) of a force."""
    g = math.sqrt(sum(c * c for c in gravity))
    up = [-c / g for c in gravity]
    along = sum(f * u for f, u in zip(force, up))
    return along, [f - along * u for f, u in zip(force, up)]


def size(vector):
    return math.sqrt(sum(c * c for c in vector))


@settings(max_examples=400, deadline=None)
@given(forces, gravities, tilts, st.one_of(st.just(0.0), st.floats(0.1, 20.0)),
       st.one_of(st.just(0.0), st.floats(20.0, 400.0)))
def test_the_limits_keep_the_vertical_first_and_give_way_horizontally(
        force, gravity, tilt, min_thrust, max_thrust):
    # the oracle: the part against gravity clamped to [min, max], then the horizontal part
    # shrunk (same direction) to what the tilt and the thrust leave
    fx, fy, fz, clipped = output_limit(max_thrust, tilt, gravity, min_thrust)(*force)
    along, horizontal = split(force, gravity)
    new_along, new_horizontal = split((fx, fy, fz), gravity)
    floor = min_thrust or (0.0 if tilt else -math.inf)
    want_along = min(max(along, floor, -(max_thrust or math.inf)), max_thrust or math.inf)
    assert new_along == pytest.approx(want_along, rel=1e-12, abs=1e-9)
    room = min(want_along * math.tan(math.radians(tilt)) if tilt else math.inf,
               math.sqrt(max(max_thrust ** 2 - want_along ** 2, 0.0)) if max_thrust
               else math.inf)
    want = min(size(horizontal), room)
    assert size(new_horizontal) == pytest.approx(want, rel=1e-9, abs=1e-9)
    if size(new_horizontal) > 1e-6:         # along the wanted horizontal part
        cosine = sum(a * b for a, b in zip(horizontal, new_horizontal)) / (
            size(horizontal) * size(new_horizontal))
        assert cosine == pytest.approx(1.0, abs=1e-9)
    if max_thrust:
        assert size((fx, fy, fz)) <= max_thrust * (1 + 1e-12)
    if min_thrust:                          # never 0, never below the horizon
        assert new_along >= min_thrust * (1 - 1e-12)
    no_limit = not (tilt or min_thrust or max_thrust)
    if along == want_along and size(horizontal) <= room or no_limit:
        assert (fx, fy, fz) == force and not clipped
    else:
        assert clipped


@given(st.lists(forces, min_size=1, max_size=4), gravities, tilts,
       st.one_of(st.just(0.0), st.floats(0.1, 20.0)),
       st.one_of(st.just(0.0), st.floats(0.0, 2.0)))
@settings(max_examples=300, deadline=None)
def test_one_force_in_floats_is_the_arrays_path_bit_for_bit(force_list, gravity, tilt, low,
                                                            extra):
    # Limits._apply_one (one vehicle: the controller at 1 kHz) against the same limits on a
    # batch of those forces (numpy's path), element for element
    limits = Limits(low + extra + 1.0 if extra else 0.0, tilt, low)
    assert limits._one is not None       # one value each: the float path is the one taken
    g = np.array(gravity)
    batch, clipped = limits.apply(np.array(force_list, dtype=float), g)
    for i, force in enumerate(force_list):
        one, one_clipped = limits.apply(np.array(force, dtype=float), g)
        assert one.tolist() == batch[i].tolist() and bool(one_clipped) == bool(clipped[i])
    nan = limits.apply(np.array([np.nan, 1.0, 2.0]), g)
    assert np.isnan(nan[0][0]) and not nan[1]


def test_a_force_below_the_horizon_becomes_the_least_thrust_at_the_tilt_limit():
    # issue 18: with a tilt limit a force with no part against gravity became F = 0, and
    # rotorpy stopped on a zero-norm cmd_acc
    fx, fy, fz, clipped = output_limit(9.81, 45.0, (0.0, 0.0, -9.81), 0.49)(40.0, 0.0, -30.0)
    assert clipped and fz == pytest.approx(0.49) and fx == pytest.approx(0.49)
    assert fy == 0.0
    # no tilt limit: the vertical part is raised to the least thrust, the horizontal kept
    assert output_limit(0.0, 0.0, (0.0, 0.0, -9.81), 0.49)(4.0, 0.0, -3.0) == (
        4.0, 0.0, pytest.approx(0.49), True)


def test_no_limit_changes_nothing_and_the_thrust_limit_keeps_the_vertical():
    assert output_limit(0.0, 0.0, (0.0, 0.0, -9.81))(30.0, 0.0, 40.0) == (30.0, 0.0, 40.0, False)
    assert output_limit(50.0, 0.0, (0.0, 0.0, -9.81))(30.0, 0.0, 40.0) == (30.0, 0.0, 40.0, False)
    # 45 N: the 40 N against gravity kept, √(45² − 40²) = 20.6 N left for the horizontal
    fx, fy, fz, clipped = output_limit(45.0, 0.0, (0.0, 0.0, -9.81))(30.0, 0.0, 40.0)
    assert clipped and (fz, fy) == (40.0, 0.0) and fx == pytest.approx(math.sqrt(425.0))
    assert output_limit(10.0, 0.0, (0.0, 0.0, -9.81))(30.0, 0.0, 40.0) == (0.0, 0.0, 10.0, True)
    # gravity 0: no up, the thrust limit scales ‖F‖
    assert output_limit(10.0, 0.0, (0.0, 0.0, 0.0))(30.0, 0.0, 40.0) == (
        pytest.approx(6.0), 0.0, pytest.approx(8.0), True)


def test_a_non_finite_force_is_left_for_the_law_to_refuse():
    for bad in ((math.nan, 0.0, 1.0), (0.0, 0.0, math.inf), (math.inf, 0.0, 5.0)):
        with np.errstate(invalid='ignore'):
            fx, fy, fz, clipped = output_limit(9.81, 45.0, (0.0, 0.0, -9.81), 0.49)(*bad)
        assert not all(map(math.isfinite, (fx, fy, fz))) and not clipped


def test_limits_per_vehicle_apply_to_their_own_vehicle():
    forces = np.array([[30.0, 0.0, 40.0]] * 3 + [[30.0, 0.0, -40.0]] * 2)
    maxima, tilts, minima = [0.0, 10.0, 0.0, 0.0, 20.0], [0.0, 0.0, 10.0, 0.0, 30.0], \
        [0.0, 0.0, 0.0, 2.0, 1.0]
    limited, clipped = Limits(maxima, tilts, minima).apply(forces, np.array([0.0, 0.0, -9.81]))
    for i in range(5):
        one = output_limit(maxima[i], tilts[i], (0.0, 0.0, -9.81), minima[i])(*forces[i])
        assert (*limited[i].tolist(), bool(clipped[i])) == one
    assert clipped.tolist() == [False, True, True, True, True]


MODEL = VehicleModel(4.0, 0.01, (0.0, 0.0, -9.81))
STATES = [((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.6, 0.0), (0.012, 0.6, 0.004),
           (0.025, 0.6, 0.008)),
          ((3.0, -2.0, 1.0), (1.0, 1.0, -1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))]


@pytest.mark.parametrize('make', [
    lambda *limits: DiscreteFTSLaw(MODEL, DiscreteGains(), Limits(*limits)),
    lambda *limits: SampledContinuousFTSLaw(MODEL, ContinuousGains(), Limits(*limits))])
@pytest.mark.parametrize('inputs', STATES)
def test_a_law_with_a_tilt_limit_is_the_free_law_then_the_limit(make, inputs):
    b, v, *points = inputs
    preview = tuple(ReferencePoint(np.array(d)) for d in points)
    free = make().force(b, v, preview)
    ours = make(60.0, 20.0).force(b, v, preview)
    fx, fy, fz, clipped = output_limit(60.0, 20.0, MODEL.gravity)(*free.force)
    assert ours.force.tolist() == [fx, fy, fz] and bool(ours.saturated) == clipped
    for name in free._fields[1:-1]:  # the certificate's values are the free law's
        np.testing.assert_array_equal(getattr(ours, name), getattr(free, name))


def test_tilt_limit_needs_gravity_and_an_angle_below_90():
    for limits, name in ((Limits(max_tilt=30.0), 'max_tilt'),
                         (Limits(min_thrust=1.0), 'min_thrust')):
        with pytest.raises(InvalidParameterError, match=f'{name} needs a nonzero gravity'):
            DiscreteFTSLaw(VehicleModel(4.0, 0.01, (0.0, 0.0, 0.0)), DiscreteGains(), limits)
    with pytest.raises(InvalidParameterError, match='min_thrust = 20 N is above max_thrust'):
        Limits(10.0, 0.0, 20.0)
    for bad in (90.0, -1.0, float('nan')):
        with pytest.raises(InvalidParameterError, match='max_tilt'):
            CONTROLLER['max_tilt'].check(bad)


def test_the_default_settings_fly_a_multirotor_envelope():
    # issue 18: the defaults limit the tilt to 45 deg, the thrust to 2 and at least 0.1 of
    # the weight (on the old defaults: no tilt limit, no least thrust)
    law = law_from(ControllerSettings(mass=0.5))
    weight = 0.5 * 9.81
    assert float(law.limits.max_tilt) == 45.0
    assert float(law.limits.max_thrust) == pytest.approx(2.0 * weight)
    assert float(law.limits.min_thrust) == pytest.approx(0.1 * weight)
    batch = law_from(ControllerSettings(), mass=np.array([0.5, 4.0]))
    np.testing.assert_allclose(batch.limits.min_thrust, [0.1 * weight, 0.4 * 9.81])


@pytest.mark.parametrize('changes, match', [
    ({'min_thrust': 0.6, 'thrust_to_weight': 0.5},
     r"'min_thrust' = 0.6 of the weight is above the largest thrust, 0.5 of it"),
    ({'min_thrust': 0.5, 'max_thrust': 10.0}, r'is above the largest thrust, 0.25'),
    ({'min_thrust': 1.0}, r"'min_thrust' = 1 is outside \[0, 1\)"),
    ({'gravity': (0.0, 0.0, 0.0)}, r'max_tilt needs a nonzero gravity.*set max_tilt: 0.0'),
])
def test_settings_refuse_limits_that_cannot_hold(changes, match):
    with pytest.raises(InvalidParameterError, match=match):
        ControllerSettings(**changes)
    assert ControllerSettings(gravity=(0.0, 0.0, 0.0), max_tilt=0.0).min_thrust == 0.1


def test_a_reference_in_free_fall_still_gets_a_thrust_direction():
    # the law's free force is 0 on a reference falling at g (a_d = g): with the defaults the
    # vehicle is still given the least thrust upright, so a - g (rotorpy's cmd_acc, an
    # autopilot's thrust) is never 0/0 (before: F = 0 exactly, a = g)
    settings = ControllerSettings(dt=0.01)
    law = law_from(settings)
    # free fall from rest on the grid of eq. (4): b_1 = b_0, b_2 = b_0 + Δt² g
    falling = tuple(ReferencePoint(np.array((0.0, 0.0, z))) for z in (0.0, 0.0, -9.81e-4))
    free = law_from(settings.changed({'max_tilt': 0.0, 'min_thrust': 0.0})).force(
        falling[0].position, (0.0, 0.0, 0.0), falling)
    np.testing.assert_allclose(free.force, 0.0, atol=1e-9)
    out = law.force(falling[0].position, (0.0, 0.0, 0.0), falling)
    assert out.saturated and out.force[2] == pytest.approx(0.1 * 4.0 * 9.81)
    a = law.model.acceleration(out.force)
    assert np.isfinite(a).all() and np.linalg.norm(a - law.model.gravity) > 0.9
