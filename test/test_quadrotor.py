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

"""rotorpy's quadrotor as a plant: cmd_acc's meaning, wind, the FTS law on it, the comparison."""

from dataclasses import replace
import json
import sys

from conftest import CONFIG
from dftc_ros.config import load_params
from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.flight import fly_stream, Stream
from dftc_ros.core.laws import discrete_gains_of
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.sim import compare
from dftc_ros.sim.cases import case_params
from dftc_ros.sim.quadrotor import (
    CASES,
    fly,
    FTS_GAINS,
    FTSController,
    GRAVITY,
    Quadrotor,
    QuadrotorPlant,
    rotorpy_run,
    SE3Controller,
    Wind,
)
import numpy as np
import pytest


def test_a_zero_acceleration_setpoint_hovers_with_thrust_equal_to_weight():
    quad = Quadrotor('hummingbird', initial_position=(1.0, 2.0, 3.0))
    held = quad.hold(np.zeros(3), 0.5)
    state = quad.state
    np.testing.assert_allclose(state.position, (1.0, 2.0, 3.0), atol=1e-9)
    np.testing.assert_allclose(state.velocity, 0.0, atol=1e-9)
    assert held.max_rotor_thrust == pytest.approx(quad.mass * 9.81, rel=1e-9)
    assert held.time_saturated == 0.0


@pytest.mark.parametrize('axis', [0, 1, 2])
def test_an_acceleration_setpoint_is_world_frame_and_z_is_up(axis):
    quad = Quadrotor('hummingbird', aero=False)
    a = np.zeros(3)
    a[axis] = 1.0
    quad.hold(a, 1.0)
    v = quad.state.velocity
    # the attitude loop and the motors lag: most of 1 m/s after 1 s, along +axis only
    assert 0.85 < v[axis] <= 1.0
    assert np.abs(np.delete(v, axis)).max() < 0.02
    if axis < 2:          # tilted towards the acceleration: body z leans along +axis
        q = quad.state.attitude
        body_z = np.array([2 * (q[0] * q[2] + q[1] * q[3]), 2 * (q[1] * q[2] - q[0] * q[3]),
                           1 - 2 * (q[0] ** 2 + q[1] ** 2)])
        assert body_z[axis] > 0.05
    assert GRAVITY[2] < 0.0


def test_a_constant_wind_pushes_the_vehicle_downwind():
    quad = Quadrotor('hummingbird', wind=Wind('constant', (2.0, 0.0, 0.0)), duration=1.0)
    quad.hold(np.zeros(3), 1.0)
    assert quad.state.velocity[0] > 0.01 and abs(quad.state.velocity[1]) < 1e-6


def test_dryden_gusts_repeat_for_a_seed_and_leave_no_torch_behind():
    wind = Wind('dryden', (1.0, 0.0, 0.0), (200.0, 200.0, 50.0), seed=3)
    a, b = wind.series(4.0), wind.series(4.0)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, replace(wind, seed=4).series(4.0))
    assert a.shape[1] == 3 and np.ptp(a[:, 1]) > 0.3          # gusts around the mean
    assert np.abs(a[:, 0] - 1.0).mean() < 2.0
    assert 'torch' not in sys.modules or hasattr(sys.modules['torch'], 'Tensor')


def test_arguments_are_checked_by_name():
    with pytest.raises(InvalidParameterError, match='vehicle must be one of'):
        Quadrotor('blimp')
    with pytest.raises(InvalidParameterError, match='step must be a positive'):
        Quadrotor(step=0.0)
    with pytest.raises(InvalidParameterError, match='wind kind must be'):
        Wind('gale')


def test_the_per_second_gains_are_the_papers_at_its_dt_and_the_bundled_rotorpy_case():
    settings = FTS_GAINS.settings(0.01)
    assert settings.beta == pytest.approx(0.01, rel=1e-12)
    assert settings.kappa == pytest.approx(0.009, rel=1e-12)
    bundled = load_params(f'{CONFIG}/rotorpy_helix.yaml')['fts_controller']
    assert (*discrete_gains_of(bundled), bundled.p) == pytest.approx(    # per second
        (settings.beta, settings.kappa, settings.p), rel=1e-3)
    assert (bundled.beta_rate, bundled.kappa_rate) == (1.0, 4.18)
    # 25 times the period: β 25 times, κ 25^(3-2/p) times, so κ/σ keeps its rate per second
    slow = FTS_GAINS.settings(0.25)
    assert slow.kappa / settings.kappa == pytest.approx(25.0 ** (3.0 - 2.0 / 1.2))


@pytest.mark.parametrize('dt, target', [(0.01, 0.01), (0.05, 0.03)])
def test_the_fts_law_with_per_second_gains_tracks_the_helix_within_the_target(dt, target):
    # from the helix's start at rest, 5 s, errors over the last 2.5 s (the comparison flies
    # 10 s from (1, 0, 0) m)
    case = replace(CASES['helix'], t_final=5.0, initial_position=(0.0, 0.6, 0.0))
    flight = fly(FTSController('fts', FTS_GAINS), case, dt)
    assert not flight.diverged
    assert flight.rms_error <= target
    assert flight.max_thrust < 20.0      # 4.9 N of weight; the start at rest asks for more


def test_a_comparison_flight_flies_the_nodes_controller_loop_and_reports_its_statuses():
    # issue 16, defect 6: quadrotor.fly was a flight loop of its own beside core.flight's, the
    # law called without the controller's decisions. Every comparison flight is now
    # fly_stream's: the FTS rows fly fts_controller's ControllerLoop, so the 1 m + 0.5 m step
    # reads as /diagnostics would show it, WARN clipped while the law previews the step, then
    # OK again; SE3Control flies the same loop, its status OK throughout
    case = replace(CASES['hover_step'], t_final=2.0)
    flight = fly(FTSController('fts', ControllerSettings()), case, 0.01)
    assert not flight.diverged
    changes = [(round(t, 6), level, code) for t, level, code in flight.statuses]
    assert changes[-2:] == [(0.98, 1, 'clipped'), (1.0, 0, 'tracking')]
    np.testing.assert_array_equal(np.flatnonzero(flight.series['saturated']), [98, 99])
    se3 = fly(SE3Controller(), case, 0.01)
    assert [code for _, _, code in se3.statuses] == ['tracking'] and se3.dv_max is None


class FailingFTSController(FTSController):
    """The FTS law, refusing every sample from its 21st call on."""

    def loop(self, dt, trajectory, plant):
        loop = super().loop(dt, trajectory, plant)
        force, calls = loop.law.force, []

        def failing(*args):
            calls.append(None)
            if len(calls) > 20:
                raise InvalidStateError('law gave a non-finite force')
            return force(*args)
        loop.law.force = failing
        return loop


def test_a_comparison_flight_whose_law_refuses_a_sample_stops_diverged():
    # the old loop stopped on the law's exception; the controller loop refuses the sample
    # (ERROR) and would fly on with the last force: the comparison stops there, diverged
    flight = fly(FailingFTSController('fts', FTS_GAINS), replace(CASES['helix'], t_final=1.0),
                 0.01)
    assert flight.diverged and flight.rms_error is None
    assert flight.reason.startswith('t = 0.200 s: the controller gave up: ')
    assert 'non-finite' in flight.reason
    assert flight.series['t'][-1] == pytest.approx(0.19) and len(flight.series['t']) == 20


def test_a_late_tick_of_an_offline_rotorpy_run_is_flown_not_an_index_error():
    # a timer tick a step late answers t_{N+1}, past the plant's last state (the campaign's
    # tick_delay axis): its row is the last state, as the run's
    run, flight = rotorpy_run(case_params('rotorpy_helix.yaml', t_final=0.5),
                              Stream(tick_delay=0.012))
    assert not flight.diverged and len(run.series['t']) == len(flight.series['tilt']) > 40


def test_a_comparison_controller_refuses_a_stream_that_is_not_ideal():
    # it reads the vehicle's whole state (attitude and rates too) from the plant, so it must
    # read it now: a latency would hand it a state newer than its odometry's
    quad = Quadrotor('hummingbird')
    case = replace(CASES['helix'], t_final=0.5)
    plant = QuadrotorPlant(quad, saturation=True, reference=case.trajectory)
    with pytest.raises(InvalidParameterError, match='ideal Stream'):
        fly_stream(SE3Controller().loop(0.01, case.trajectory, plant), plant, case.trajectory,
                   Stream(latency=0.02), case.t_final)


def test_the_quick_comparison_writes_its_table_json_and_figures(tmp_path):
    assert compare.main(['--quick', '--jobs', '1', '--out', str(tmp_path)]) == 0
    record = json.loads((tmp_path / 'comparison.json').read_text())
    assert {(f['controller'], f['dt']) for f in record['flights']} == {
        (c, dt) for c in compare.QUICK['plan']['helix'] for dt in compare.QUICK['dts']}
    text = (tmp_path / 'comparison.md').read_text()
    assert 'python -m dftc_ros.sim.compare --quick' in text
    assert '| SE3Control (rotorpy) | 0.05 |' in text
    for name in ('rms_vs_dt.png', 'helix_error.png'):
        assert (tmp_path / name).stat().st_size > 10_000
