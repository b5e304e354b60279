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
N vehicles in one ``simulate`` call against N one-vehicle calls, and ``dftc_monte_carlo``.

Vehicle i of a run over arrays of shape (N, 3) (gains, masses and limits one per vehicle)
must be the run ``simulate`` gives for vehicle i alone (arrays of shape (3,)): every sample
of b_k, v_k, F_k, b̃_k and 𝒱_k to 1e-12 of that signal's largest value (bit for bit by
construction), and the same summary (ΔV_max, settling time, final error, peak thrust,
divergence).
"""

import json

from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.laws import (
    ContinuousGains,
    DiscreteFTSLaw,
    DiscreteGains,
    Limits,
    SampledContinuousFTSLaw,
)
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.plant import Disturbance, LGVIPlant
from dftc_ros.core.simulate import simulate
from dftc_ros.core.trajectory import Helix, Hover
import numpy as np
from paper_form import random_spd
import pytest

RTOL = 1e-12
PAPER_GRAVITY = (0.0, 0.0, 9.81)
SIGNALS = ('position', 'velocity', 'force', 'position_error', 'lyapunov')


def random_batch(scheme, n, seed, full=False):
    """Gains (P as (N, 3) diagonals, or full (N, 3, 3)), masses, initial states."""
    rng = np.random.default_rng(seed)
    spread = rng.uniform(0.5, 2.0, (5, n))
    if scheme == 'discrete':
        P = random_spd(rng, n, 4.0) if full else 4.0 * rng.uniform(0.5, 2.0, (n, 3))
        gains = DiscreteGains(P, 0.01 * spread[0], 0.009 * spread[1], rng.uniform(1.1, 1.6, n))
    else:
        P_r = random_spd(rng, n, 5.0) if full else 5.0 * rng.uniform(0.5, 2.0, (n, 3))
        gains = ContinuousGains(P_r, 0.8 * spread[0], rng.uniform(1.1, 1.6, n))
    initial = State(np.array([1.0, 0.0, 0.0]) + rng.uniform(-1.0, 1.0, (n, 3)),
                    rng.uniform(-0.5, 0.5, (n, 3)))
    return gains, initial, 4.0 * spread[2]


def batch_law(gains, model, limits=None):
    law = DiscreteFTSLaw if isinstance(gains, DiscreteGains) else SampledContinuousFTSLaw
    return law(model, gains, limits)


def vehicle(i, gains, initial, model, limits=None):
    """(law, model, state) of vehicle i alone: every per-vehicle value taken at i."""
    def at(x):
        x = np.asarray(x)
        return x[i] if x.ndim else x
    one = VehicleModel(float(at(model.mass)), model.dt, model.gravity)
    if isinstance(gains, DiscreteGains):
        law = DiscreteFTSLaw(one, DiscreteGains(gains.P[i], at(gains.beta), at(gains.kappa),
                                                at(gains.p)),
                             limits and Limits(at(limits.max_thrust), at(limits.max_tilt)))
    else:
        law = SampledContinuousFTSLaw(
            one, ContinuousGains(gains.P_r[i], at(gains.kappa_t), at(gains.p)),
            limits and Limits(at(limits.max_thrust), at(limits.max_tilt)))
    return law, one, State(initial.position[i], initial.velocity[i])


def assert_vehicle_is_its_own_run(batch, i, run):
    k = run.t.size
    assert batch.summary(i)['samples'] == k
    for name in SIGNALS:
        ours, theirs = getattr(batch, name)[:k, i], getattr(run, name)
        scale = np.max(np.abs(theirs)) if theirs.size else 0.0
        np.testing.assert_allclose(ours, theirs, rtol=0.0, atol=RTOL * scale,
                                   err_msg=f'vehicle {i}: {name}')
    assert np.isnan(batch.position[k:, i]).all()
    ours, theirs = batch.summary(i), run.summary()
    for key in ('samples', 'diverged', 'settling_time', 'scheme', 'dt', 't_final'):
        assert ours[key] == theirs[key], (i, key)
    for key in ('dV_max', 'final_position_error', 'max_thrust'):
        if theirs[key] is None:
            assert ours[key] is None, (i, key)
        else:
            np.testing.assert_allclose(ours[key], theirs[key], rtol=RTOL, atol=1e-300,
                                       err_msg=f'vehicle {i}: {key}')


def check_every_vehicle(gains, initial, model, trajectory, t_final, limits=None,
                        disturbance=None):
    batch = simulate(batch_law(gains, model, limits), LGVIPlant(model, disturbance),
                     trajectory, initial, t_final)
    runs = []
    for i in range(initial.position.shape[0]):
        law, one, state = vehicle(i, gains, initial, model, limits)
        run = simulate(law, LGVIPlant(one, disturbance), trajectory, state, t_final)
        assert_vehicle_is_its_own_run(batch, i, run)
        runs.append(run)
    return batch, runs


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
@pytest.mark.parametrize('dt, t_final', [(0.01, 2.0), (0.05, 6.0), (0.1, 20.0)])
def test_every_vehicle_is_its_own_run(scheme, dt, t_final):
    gains, initial, mass = random_batch(scheme, 6, seed=int(dt * 1000))
    batch, _ = check_every_vehicle(gains, initial, VehicleModel(mass, dt, PAPER_GRAVITY),
                                   Helix(), t_final)
    assert batch.position.shape == (round(t_final / dt) + 1, 6, 3)
    if scheme == 'discrete':
        # the premise of Table I holds vehicle by vehicle: 𝒱 rises by float noise at most
        assert batch.metrics.dv_max.max() < 1e-20


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
def test_full_spd_gains_thrust_and_tilt_limits_and_a_disturbance(scheme):
    # P (or P_r) a full SPD matrix per vehicle, max_thrust and max_tilt per vehicle (0 = none)
    n = 6
    gains, initial, mass = random_batch(scheme, n, seed=3, full=True)
    assert (gains.P if scheme == 'discrete' else gains.P_r).shape == (n, 3, 3)
    limits = Limits([0.0, 45.0, 50.0, 60.0, 0.0, 48.0], [0.0, 0.0, 20.0, 30.0, 10.0, 25.0])
    wind = Disturbance((0.5, -0.2, 0.0), (0.3, 0.3, 0.0), 0.7)
    model = VehicleModel(mass, 0.02, PAPER_GRAVITY)
    batch, runs = check_every_vehicle(gains, initial, model, Helix(), 3.0, limits, wind)
    clipped = [bool(run.saturated.any()) for run in runs]
    assert sum(clipped) >= 3 and not clipped[0]  # the limits bite, and only where set
    assert np.array_equal(batch.saturated.any(axis=0), clipped)
    unrecorded = simulate(batch_law(gains, model, limits), LGVIPlant(model, wind), Helix(),
                          initial, 3.0, record=False)
    assert unrecorded.series == {}
    assert [unrecorded.summary(i) for i in range(n)] == [batch.summary(i) for i in range(n)]


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
def test_a_diverging_vehicle_stops_where_its_own_run_stops(scheme):
    # Vehicle 5 starts at 9e5 m/s and leaves the 1e6 envelope after a few steps; the others
    # start far out (up to 300 km) but are brought back.
    gains, initial, mass = random_batch(scheme, 6, seed=1)
    position, velocity = initial.position.copy(), initial.velocity.copy()
    position[:, 0] += [0.0, 3e4, 6e4, 1e5, 3e5, 0.0]
    velocity[5, 2] = 9e5
    batch, runs = check_every_vehicle(gains, State(position, velocity),
                                      VehicleModel(mass, 0.1, PAPER_GRAVITY), Helix(), 5.0)
    assert batch.diverged.tolist() == [False] * 5 + [True]
    assert 1 < batch.summary(5)['samples'] < 50
    assert batch.reason.startswith('k = ') and 'left the envelope' in batch.reason
    assert runs[5].reason.split(':')[0] == batch.reason.split(':')[0]  # the same k
    assert [run.summary()['diverged'] for run in runs] == [False] * 5 + [True]


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
def test_a_vehicle_on_its_setpoint_takes_the_singular_branch(scheme):
    # b̃_0 = 0 exactly: the floor of (b̃ᵀPb̃)^{1-1/p} and the continuous law's σ = 0 branch;
    # b̃_0 = 1e-160 m: b̃ᵀPb̃ is subnormal, where 2·(½q) = q fails.
    gains, _, _ = random_batch(scheme, 4, seed=5)
    initial = State([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.3, -0.2, 0.1], [1e-160, 0.0, 0.0]],
                    [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    batch, _ = check_every_vehicle(gains, initial, VehicleModel(2.0, 0.05, PAPER_GRAVITY),
                                   Hover((0.0, 0.0, 0.0)), 3.0)
    assert batch.settling_time[0] == 0.0


def test_per_vehicle_inputs_are_checked_and_errors_name_the_vehicle():
    with pytest.raises(InvalidParameterError, match=r'vehicle 2: .*p.* = 2.5 is outside'):
        DiscreteGains(np.ones((4, 3)), 0.01, 0.009, [1.2, 1.2, 2.5, 1.2])
    with pytest.raises(InvalidParameterError, match='P of vehicle 1 must be positive definite'):
        DiscreteGains([[1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]],
                      0.01, 0.009, 1.2)
    with pytest.raises(InvalidParameterError, match='P_r of vehicle 0 must be symmetric'):
        ContinuousGains(np.array([[[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]]),
                        0.8, 1.2)
    with pytest.raises(InvalidParameterError, match=r'vehicle 0: .*mass'):
        VehicleModel([-1.0, 1.0, 1.0])
    with pytest.raises(InvalidParameterError, match=r'vehicle 1: .*max_tilt'):
        Limits(0.0, [10.0, 95.0])
    with pytest.raises(InvalidStateError, match='velocity'):
        State(np.zeros((2, 3)), [[0.0, 0.0, 0.0], [2e6, 0.0, 0.0]])


def test_monte_carlo_command_writes_the_figure_and_the_quantiles(tmp_path):
    from dftc_ros.sim import monte_carlo
    code = monte_carlo.main(['--vehicles', '40', '--dt', '0.05', '0.1', '--t-final', '4',
                             '--csv', '--quiet', '--out', str(tmp_path)])
    assert code == 0
    assert (tmp_path / 'monte_carlo.png').stat().st_size > 10_000
    summary = json.loads((tmp_path / 'monte_carlo.json').read_text())
    groups = {(g['scheme'], g['dt']): g for g in summary['groups']}
    assert set(groups) == {(s, dt) for s in ('discrete', 'continuous') for dt in (0.05, 0.1)}
    for dt in (0.05, 0.1):
        # Table I over random vehicles: the sampled continuous law's 𝒱 rises, the discrete's
        # by float noise at most
        assert groups[('continuous', dt)]['dV_max_rise_fraction'] > 0.5
        assert groups[('discrete', dt)]['dV_max']['p50'] < 1e-12
        assert groups[('discrete', dt)]['vehicles'] == 40
    rows = (tmp_path / 'vehicles.csv').read_text().splitlines()
    assert len(rows) == 1 + 4 * 40
    assert rows[0].split(',')[:4] == ['scheme', 'dt', 'vehicle', 'x0']


def test_monte_carlo_vehicle_is_the_one_vehicle_run_of_its_draw():
    # a full SPD P and a tilt limit, drawn around the file: vehicle i of the group is the
    # run of its own drawn values
    from dftc_ros.config import with_overrides
    from dftc_ros.sim import monte_carlo
    from dftc_ros.sim.cases import case_params
    params = with_overrides(case_params('paper_dt0p05.yaml'),
                            {'P': [4.0, 0.5, 0.0, 0.5, 4.0, 0.0, 0.0, 0.0, 4.0],
                             'max_tilt': 30.0})
    draw = monte_carlo.draw(params, 5, monte_carlo.Spread(), np.random.default_rng(2))
    P = draw.values['P']
    np.testing.assert_array_equal(P, P.transpose(0, 2, 1))
    assert np.all(P[:, 0, 1] != 0.0)
    results = monte_carlo.run_all(params, draw, ['discrete'], [0.05], 2.0, 1e-2)
    batch, summary = results[('discrete', 0.05)]
    assert summary['vehicles'] == 5
    control, plant = params['fts_controller'], params['lgvi_plant']
    for i in range(5):
        model = VehicleModel(draw.mass[i], 0.05, control.gravity)
        weight = float(np.sqrt(sum(g * g for g in control.gravity)))
        law = DiscreteFTSLaw(model, DiscreteGains(P[i], draw.values['beta'][i],
                                                  draw.values['kappa'][i], draw.values['p'][i]),
                             Limits(control.thrust_to_weight * draw.mass[i] * weight, 30.0))
        run = simulate(law, LGVIPlant(VehicleModel(draw.mass[i], 0.05, plant.gravity)),
                       Helix(), State(draw.initial.position[i], draw.initial.velocity[i]),
                       2.0, tolerance=1e-2)
        assert batch.summary(i) == run.summary()


def test_monte_carlo_accepts_a_full_spd_p_and_a_tilt_limit(tmp_path, capsys):
    from dftc_ros.sim import monte_carlo
    params = tmp_path / 'params.yaml'
    params.write_text('fts_controller:\n  ros__parameters:\n'
                      '    P: [4.0, 0.5, 0.0, 0.5, 4.0, 0.0, 0.0, 0.0, 4.0]\n'
                      '    max_tilt: 30.0\n')
    code = monte_carlo.main(['--params-file', str(params), '--vehicles', '8', '--dt', '0.1',
                             '--t-final', '2', '--quiet', '--out', str(tmp_path / 'out')])
    assert code == 0, capsys.readouterr().err
    groups = json.loads((tmp_path / 'out' / 'monte_carlo.json').read_text())['groups']
    assert {g['scheme'] for g in groups} == {'discrete', 'continuous'}


@pytest.mark.parametrize('args, message', [
    (['--vehicles', '0'], '--vehicles must be >= 1'),
    (['--t-final', 'nan'], '--t-final must be > 0 s'),
    (['--dt', '0'], '--dt must be > 0 s'),
    (['--p-range', '1.5', '2.5'], 'p range must satisfy'),
])
def test_monte_carlo_refuses_bad_arguments_in_one_line(tmp_path, capsys, args, message):
    from dftc_ros.sim import monte_carlo
    assert monte_carlo.main(args + ['--out', str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('dftc_monte_carlo: error: ')
    assert message in err[0]
