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

"""Blend: a trajectory changed while running is blended in, never a jump (issue 18, part 3)."""

from dftc_ros.core.trajectory import Blend, Helix, Hover, Waypoints
import numpy as np
import pytest

STEP = Blend(Hover((0.0, 0.0, 0.0)), Hover((1.0, 0.0, 0.5)), 1.0)


@pytest.mark.parametrize('blend', [STEP, Blend(Hover((0.0, 0.0, 0.0)), Helix(), 0.5, 2.0, 5.0),
                                   Blend(Helix(), Helix(centre=(0.5, 0.0, 0.0)), 2.0)])
def test_a_blend_is_smooth_with_exact_derivatives_within_its_limits(blend):
    T, h = blend.duration, 1e-6
    for t in np.linspace(blend.at, blend.at + T, 41)[1:-1]:
        point, before, after = blend.sample(t), blend.sample(t - h), blend.sample(t + h)
        np.testing.assert_allclose((after.position - before.position) / (2 * h),
                                   point.velocity, atol=1e-7)
        np.testing.assert_allclose((after.velocity - before.velocity) / (2 * h),
                                   point.acceleration, atol=1e-6)

    def extra(t):          # what the blend adds to the mix of the two accelerations
        tau = (t - blend.at) / T
        s = tau ** 3 * (10 - 15 * tau + 6 * tau * tau)
        old, new = blend.old.sample(t).acceleration, blend.new.sample(t).acceleration
        return float(np.linalg.norm(blend.sample(t).acceleration - old - s * (new - old)))
    extra = [extra(t) for t in np.linspace(blend.at, blend.at + T, 2001)]
    assert max(extra) <= blend.max_acceleration * (1 + 1e-9)
    # the old trajectory up to the change, the new one from the end of the blend, bit for bit
    for t in (0.0, blend.at):
        assert blend.sample(t).position.tolist() == blend.old.sample(t).position.tolist()
    for t in (blend.at + T, blend.at + T + 1.0):
        assert blend.sample(t).position.tolist() == blend.new.sample(t).position.tolist()


def test_a_1_m_setpoint_step_is_spread_over_the_time_its_limits_need():
    # 1.12 m: the jerk limit (10 m/s³) sets T = (60 D / 10)^(1/3) = 1.89 s; peak 1.8 m/s²
    assert STEP.duration == pytest.approx((60 * np.hypot(1.0, 0.5) / 10.0) ** (1 / 3))
    peak = max(float(np.linalg.norm(STEP.sample(t).acceleration))
               for t in np.linspace(1.0, 1.0 + STEP.duration, 2001))
    assert 1.7 < peak <= 3.0
    assert Blend(Hover(), Hover(), 1.0).duration == 0.0      # nothing moved: no blend


def test_waypoints_fly_straight_lines_at_speed_and_round_the_corners_within_the_limit():
    # issue 18: a reference with corners, shaped as a setpoint moved is (max_acceleration 0:
    # sharp corners, the velocity jumping at each)
    square = [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.5]
    rounded, sharp = Waypoints(square, 0.5), Waypoints(square, 0.5, max_acceleration=0.0)
    times = np.arange(0.0, 9.0, 0.001)
    assert max(float(np.linalg.norm(rounded.sample(t).acceleration)) for t in times) <= 3.01
    for t, point in ((0.0, [0, 0, 0]), (1.0, [0.5, 0, 0]), (2.0, [1, 0, 0]), (4.0, [1, 1, 0]),
                     (4.0 + np.hypot(1.0, 0.5) / 0.5, [0, 1, 0.5])):   # 0.5 m/s on each line
        assert sharp.sample(t).position.tolist() == pytest.approx(point)
    assert sharp.sample(1.999).velocity.tolist() == [0.5, 0.0, 0.0]
    assert sharp.sample(2.0).velocity.tolist() == [0.0, 0.5, 0.0]   # the corner: a jump
    for trajectory in (rounded, sharp):                # then it holds the last point
        assert trajectory.sample(20.0).position.tolist() == [0.0, 1.0, 0.5]
    gap = max(float(np.linalg.norm(rounded.sample(t).position - sharp.sample(t).position))
              for t in times)
    assert 0.0 < gap < 0.3                   # a rounded corner (0.21 m), not another path
