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

"""Output limits of the laws: max_thrust and the tilt limit (core.laws.Limits)."""

import math

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.laws import (
    ContinuousGains,
    DiscreteFTSLaw,
    DiscreteGains,
    Limits,
    SampledContinuousFTSLaw,
)
from dftc_ros.core.model import VehicleModel
from dftc_ros.core.params import CONTROLLER
from dftc_ros.core.trajectory import ReferencePoint
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest


def output_limit(max_thrust, max_tilt, gravity):
    """Return the limit as a function of one force: (fx, fy, fz, clipped)."""
    def limit(*force):
        f, clipped = Limits(max_thrust, max_tilt).apply(np.array(force, dtype=float),
                                                        np.array(gravity, dtype=float))
        return (*f.tolist(), bool(clipped))
    return limit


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


def test_no_limit_changes_nothing_and_thrust_alone_scales():
    assert output_limit(0.0, 0.0, (0.0, 0.0, -9.81))(30.0, 0.0, 40.0) == (30.0, 0.0, 40.0, False)
    assert output_limit(10.0, 0.0, (0.0, 0.0, -9.81))(30.0, 0.0, 40.0) == (6.0, 0.0, 8.0, True)


def test_limits_per_vehicle_apply_to_their_own_vehicle():
    forces = np.array([[30.0, 0.0, 40.0], [30.0, 0.0, 40.0], [30.0, 0.0, 40.0]])
    limited, clipped = Limits([0.0, 10.0, 0.0], [0.0, 0.0, 10.0]).apply(
        forces, np.array([0.0, 0.0, -9.81]))
    for i in range(3):
        one = output_limit([0.0, 10.0, 0.0][i], [0.0, 0.0, 10.0][i], (0.0, 0.0, -9.81))(
            30.0, 0.0, 40.0)
        assert (*limited[i].tolist(), bool(clipped[i])) == one
    assert clipped.tolist() == [False, True, True]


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
    with pytest.raises(InvalidParameterError, match='max_tilt needs a nonzero gravity'):
        DiscreteFTSLaw(VehicleModel(4.0, 0.01, (0.0, 0.0, 0.0)), DiscreteGains(),
                       Limits(max_tilt=30.0))
    for bad in (90.0, -1.0, float('nan')):
        with pytest.raises(InvalidParameterError, match='max_tilt'):
            CONTROLLER['max_tilt'].check(bad)
