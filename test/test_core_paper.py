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
The paper's results, offline (issue 2, "Targets"): Table I and the 46 N bound of Fig. 1.

The three paper cases are read from the bundled parameter files, exactly as ``dftc_sim``
and the nodes read them, and run with the core only.
"""

from pathlib import Path

from dftc_ros.config import load_params, scenario_of, with_overrides
from dftc_ros.core.settings import steps_for
from dftc_ros.core.simulate import run_scenario
import numpy as np
import pytest

CONFIG = Path(__file__).resolve().parents[1] / 'config'
CASES = {0.01: ('paper_dt0p01.yaml', 5.0), 0.05: ('paper_dt0p05.yaml', 10.0),
         0.1: ('paper_dt0p1.yaml', 30.0)}
_runs = {}


def run(file_name: str, scheme: str):
    """Run one parameter file and scheme in closed loop (cached: runs are deterministic)."""
    key = (file_name, scheme)
    if key not in _runs:
        params = with_overrides(load_params(CONFIG / file_name), {'scheme': scheme})
        result = run_scenario(scenario_of(params))
        _runs[key] = (result, result.summary())
    return _runs[key]


@pytest.mark.parametrize('dt', sorted(CASES))
def test_config_is_the_paper_case(dt):
    # Guard: the targets below mean something only for the paper's set-up (Sec. V).
    file_name, t_final = CASES[dt]
    params = load_params(CONFIG / file_name)
    plant, ctrl, traj = (params[n] for n in ('lgvi_plant', 'fts_controller',
                                             'trajectory_publisher'))
    assert plant.dt == ctrl.dt == traj.dt == dt
    assert plant.t_final == t_final
    assert plant.mass == ctrl.mass == 4.0
    assert plant.gravity == ctrl.gravity == (0.0, 0.0, 9.81)  # the paper's +g e3
    assert plant.initial_position == (1.0, 0.0, 0.0)
    assert plant.initial_velocity == (0.0, 0.0, 0.0)
    assert (ctrl.P, ctrl.beta, ctrl.kappa) == ((4.0,), 0.01, 0.009)
    assert (ctrl.P_r, ctrl.kappa_t) == ((5.0,), 0.8)
    assert ctrl.max_thrust == 0.0
    assert traj.type == 'helix'
    assert (traj.radius_x, traj.radius_y, traj.climb_rate) == (0.4, 0.6, 0.4)
    assert traj.omega == pytest.approx(np.pi, rel=1e-15)
    assert traj.centre == (0.0, 0.0, 0.0)


@pytest.mark.parametrize('dt', sorted(CASES))
def test_discrete_scheme_meets_the_targets(dt):
    file_name, t_final = CASES[dt]
    result, summary = run(file_name, 'discrete')
    assert not result.diverged, result.reason
    assert result.t.size == steps_for(t_final, dt) + 1
    assert summary['dV_max'] <= 1e-20
    assert summary['final_position_error'] <= 1e-9
    # 𝒱_k itself falls by many orders: the bound on ΔV_max is not met by a flat 𝒱.
    assert result.lyapunov[-1] <= 1e-15 * result.lyapunov[0]
    assert not result.saturated.any()


def test_discrete_thrust_stays_under_46_newtons_at_dt_0p01():
    # Fig. 1 of the paper: "the total magnitude of the thrust force does not exceed 46 N".
    _, summary = run(CASES[0.01][0], 'discrete')
    assert summary['max_thrust'] <= 46.0


@pytest.mark.parametrize('dt', sorted(CASES))
def test_sampled_continuous_scheme_lets_lyapunov_grow(dt):
    result, summary = run(CASES[dt][0], 'continuous')
    assert not result.diverged, result.reason
    assert summary['dV_max'] > 1e-7


def test_sampled_continuous_growth_rises_with_the_step():
    # Table I's trend: ΔV_max at Δt = 0.1 is at least ten times that at Δt = 0.01.
    small = run(CASES[0.01][0], 'continuous')[1]['dV_max']
    large = run(CASES[0.1][0], 'continuous')[1]['dV_max']
    assert large >= 10.0 * small
    middle = run(CASES[0.05][0], 'continuous')[1]['dV_max']
    assert small < middle < large


@pytest.mark.parametrize('dt', sorted(CASES))
def test_discrete_beats_sampled_continuous_on_every_case(dt):
    discrete = run(CASES[dt][0], 'discrete')[1]
    continuous = run(CASES[dt][0], 'continuous')[1]
    assert discrete['dV_max'] * 1e10 < continuous['dV_max']
    assert discrete['final_position_error'] * 1e3 < continuous['final_position_error']


def test_enu_frame_needs_more_thrust_than_the_paper_frame():
    # The same helix flown in REP-103 ENU climbs against gravity instead of descending with
    # it, so its transient peak is above the paper's 46 N: the frames are not cosmetic.
    enu_result, enu = run('enu_helix.yaml', 'discrete')
    params = load_params(CONFIG / 'enu_helix.yaml')
    assert params['lgvi_plant'].gravity == params['fts_controller'].gravity == (
        0.0, 0.0, -9.81)
    paper = run(CASES[0.01][0], 'discrete')[1]
    assert enu['max_thrust'] > 46.0
    assert enu['max_thrust'] > paper['max_thrust'] + 5.0
    # The law does not care about the frame: it converges as well as in the paper's.
    assert enu['dV_max'] <= 1e-20
    assert enu['final_position_error'] <= 1e-9
    # Once on the helix the thrust is the same in both frames, m ‖a_d - g‖ (constant climb).
    steady = np.linalg.norm(enu_result.force[-1])
    expected = 4.0 * np.hypot(9.81, 0.6 * np.pi ** 2 * abs(np.cos(np.pi * 5.0)))
    assert steady == pytest.approx(expected, rel=1e-3)
