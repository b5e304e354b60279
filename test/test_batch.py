"""The batch closed loop (core/batch.py) against the scalar one (core/simulate.py).

Vehicle i of ``simulate_batch`` must be the run ``simulate`` gives for ``vehicle(i, ...)``:
every sample of b_k, v_k, F_k, b̃_k and 𝒱_k to 1e-12 of that signal's largest value, and the
same metrics (ΔV_max, settling time, final error, peak thrust, divergence).
"""

import json

import numpy as np
import pytest

from dftc_ros.core.batch import (
    BatchInitial,
    ContinuousBatchGains,
    DiscreteBatchGains,
    largest_square_within,
    simulate_batch,
    vehicle,
)
from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.model import VehicleModel
from dftc_ros.core.plant import Disturbance
from dftc_ros.core.simulate import simulate
from dftc_ros.core.trajectory import Helix, Hover

RTOL = 1e-12
PAPER_GRAVITY = (0.0, 0.0, 9.81)


def random_batch(scheme, n, seed):
    """Gains, masses and initial states spread around the paper's values."""
    rng = np.random.default_rng(seed)
    spread = rng.uniform(0.5, 2.0, (5, n))
    if scheme == 'discrete':
        gains = DiscreteBatchGains(4.0 * rng.uniform(0.5, 2.0, (n, 3)), 0.01 * spread[0],
                                   0.009 * spread[1], rng.uniform(1.1, 1.6, n))
    else:
        gains = ContinuousBatchGains(5.0 * rng.uniform(0.5, 2.0, (n, 3)), 0.8 * spread[0],
                                     rng.uniform(1.1, 1.6, n))
    initial = BatchInitial(np.array([1.0, 0.0, 0.0]) + rng.uniform(-1.0, 1.0, (n, 3)),
                           rng.uniform(-0.5, 0.5, (n, 3)))
    return gains, initial, 4.0 * spread[2]


def assert_vehicle_is_the_scalar_run(batch, i, run):
    assert batch.samples[i] == run.t.size
    k = run.t.size
    for name, ours, theirs in (('position', batch.position[i, :k], run.position),
                               ('velocity', batch.velocity[i, :k], run.velocity),
                               ('force', batch.force[i, :k], run.force),
                               ('position_error', batch.position_error[i, :k],
                                run.position_error),
                               ('lyapunov', batch.lyapunov[i, :k], run.lyapunov)):
        scale = np.max(np.abs(theirs)) if theirs.size else 0.0
        np.testing.assert_allclose(ours, theirs, rtol=0.0, atol=RTOL * scale,
                                   err_msg=f'vehicle {i}: {name}')
    assert np.isnan(batch.position[i, k:]).all()
    ours, theirs = batch.summary(i), run.summary(batch.settling_tolerance)
    for key in ('samples', 'diverged', 'settling_time'):
        assert ours[key] == theirs[key], (i, key)
    for key in ('dV_max', 'final_position_error', 'max_thrust'):
        if theirs[key] is None:
            assert np.isnan(ours[key]), (i, key)
        else:
            np.testing.assert_allclose(ours[key], theirs[key], rtol=RTOL, atol=1e-300,
                                       err_msg=f'vehicle {i}: {key}')


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
@pytest.mark.parametrize('dt, t_final', [(0.01, 2.0), (0.05, 6.0), (0.1, 20.0)])
def test_every_vehicle_is_its_scalar_run(scheme, dt, t_final):
    n = 8
    gains, initial, mass = random_batch(scheme, n, seed=int(dt * 1000))
    model = VehicleModel(4.0, dt, PAPER_GRAVITY)
    batch = simulate_batch(gains, Helix(), initial, t_final, model, mass=mass, record=True)
    assert batch.vehicles == n and batch.steps == round(t_final / dt)
    for i in range(n):
        law, plant, state = vehicle(i, gains, initial, model, mass=mass)
        assert law.model.mass == mass[i]
        assert_vehicle_is_the_scalar_run(batch, i, simulate(law, plant, Helix(), state,
                                                            t_final))
    if scheme == 'discrete':
        # the premise of Table I holds vehicle by vehicle: 𝒱 rises by float noise at most
        assert batch.dv_max.max() < 1e-20


def test_clipping_disturbance_and_metrics_without_recording():
    n = 6
    gains, initial, mass = random_batch('discrete', n, seed=3)
    model = VehicleModel(4.0, 0.02, PAPER_GRAVITY)
    limit = np.array([0.0, 45.0, 50.0, 60.0, 0.0, 48.0])
    wind = Disturbance((0.5, -0.2, 0.0), (0.3, 0.3, 0.0), 0.7)
    kwargs = dict(mass=mass, disturbance=wind, max_thrust=limit, settling_tolerance=1e-4)
    recorded = simulate_batch(gains, Helix(), initial, 4.0, model, record=True, **kwargs)
    plain = simulate_batch(gains, Helix(), initial, 4.0, model, **kwargs)
    assert plain.position is None
    clipped = 0
    for i in range(n):
        law, plant, state = vehicle(i, gains, initial, model, mass=mass, disturbance=wind,
                                    max_thrust=limit)
        run = simulate(law, plant, Helix(), state, 4.0)
        clipped += run.saturated.any()
        assert_vehicle_is_the_scalar_run(recorded, i, run)
        assert plain.summary(i) == recorded.summary(i)
    assert clipped >= 2  # the limits bite on some vehicles


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
def test_a_diverging_vehicle_stops_where_the_scalar_run_stops(scheme):
    # Vehicle 5 starts at 9e5 m/s and leaves the 1e6 envelope after a few steps; the others
    # start far out (up to 300 km) but are brought back.
    n = 6
    gains, initial, mass = random_batch(scheme, n, seed=1)
    position, velocity = initial.position.copy(), initial.velocity.copy()
    position[:, 0] += [0.0, 3e4, 6e4, 1e5, 3e5, 0.0]
    velocity[5, 2] = 9e5
    initial = BatchInitial(position, velocity)
    model = VehicleModel(4.0, 0.1, PAPER_GRAVITY)
    batch = simulate_batch(gains, Helix(), initial, 5.0, model, mass=mass, record=True)
    assert batch.diverged.tolist() == [False] * 5 + [True]
    assert 1 < batch.samples[5] < batch.steps
    for i in range(n):
        law, plant, state = vehicle(i, gains, initial, model, mass=mass)
        run = simulate(law, plant, Helix(), state, 5.0)
        assert run.diverged == batch.diverged[i]
        assert_vehicle_is_the_scalar_run(batch, i, run)


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
def test_a_vehicle_on_its_setpoint_takes_the_singular_branch(scheme):
    # b̃_0 = 0 exactly: the floor of (b̃ᵀPb̃)^{1-1/p} and the continuous law's σ = 0 branch;
    # b̃_0 = 1e-160 m: b̃ᵀPb̃ is subnormal, where 2·(½q) = q fails.
    gains, _, _ = random_batch(scheme, 4, seed=5)
    setpoint = (0.0, 0.0, 0.0)
    initial = BatchInitial([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.3, -0.2, 0.1],
                            [1e-160, 0.0, 0.0]],
                           [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0],
                            [0.0, 0.0, 0.0]])
    model = VehicleModel(2.0, 0.05, PAPER_GRAVITY)
    batch = simulate_batch(gains, Hover(setpoint), initial, 3.0, model, record=True)
    for i in range(4):
        law, plant, state = vehicle(i, gains, initial, model)
        run = simulate(law, plant, Hover(setpoint), state, 3.0)
        assert_vehicle_is_the_scalar_run(batch, i, run)
    assert batch.settling_time[0] == 0.0


@pytest.mark.parametrize('tolerance', [0.0, 1e-300, 1e-6, 0.1, 1.0, 3.0, 1e150, 1e200])
def test_the_squared_tolerance_is_exact(tolerance):
    # ‖b̃‖ <= tol is tested as b̃ᵀb̃ <= limit; the two must agree on every square (>= 0 or NaN).
    limit = largest_square_within(tolerance)
    with np.errstate(over='ignore', invalid='ignore'):
        assert np.sqrt(limit) <= tolerance < np.sqrt(np.nextafter(limit, np.inf))
        rng = np.random.default_rng(0)
        squares = np.abs(np.concatenate([
            limit * (1.0 + rng.uniform(-1e-15, 1e-15, 2000)),
            np.nextafter(limit, [-np.inf, np.inf]), [np.nan, limit, 0.0]]))
        assert np.array_equal(squares <= limit, np.sqrt(squares) <= tolerance)


def test_inputs_are_checked_and_errors_name_the_vehicle():
    with pytest.raises(InvalidParameterError, match=r'p\[2\] = 2.5 is outside \(1, 2\)'):
        DiscreteBatchGains(np.ones((4, 3)), 0.01, 0.009, [1.2, 1.2, 2.5, 1.2])
    with pytest.raises(InvalidParameterError, match=r'P must have shape \(4, 3\)'):
        DiscreteBatchGains(np.ones((4, 2)), 0.01, 0.009, [1.2] * 4)
    with pytest.raises(InvalidParameterError, match=r'P_r\[1\] = \[1.0, -1.0, 1.0\]'):
        ContinuousBatchGains([[1.0, 1.0, 1.0], [1.0, -1.0, 1.0]], 0.8, 1.2)
    with pytest.raises(InvalidParameterError, match='one value per vehicle'):
        DiscreteBatchGains((4.0, 4.0, 4.0), 0.01, 0.009, 1.2)
    gains = DiscreteBatchGains((4.0, 4.0, 4.0), 0.01, 0.009, 1.2, n=3)
    assert gains.beta.shape == (3,)
    with pytest.raises(InvalidStateError, match=r'initial velocity\[1\]'):
        BatchInitial(np.zeros((2, 3)), [[0.0, 0.0, 0.0], [2e6, 0.0, 0.0]])
    with pytest.raises(InvalidParameterError, match='gains are for 3 vehicles, initial states '
                                                    'for 2'):
        simulate_batch(gains, Helix(), BatchInitial(np.zeros((2, 3)), np.zeros((2, 3))), 1.0,
                       VehicleModel())
    with pytest.raises(InvalidParameterError, match=r'mass\[0\] = -1'):
        simulate_batch(gains, Helix(), BatchInitial(np.zeros((3, 3)), np.zeros((3, 3))), 1.0,
                       VehicleModel(), mass=[-1.0, 1.0, 1.0])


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


@pytest.mark.parametrize('line, message', [
    ('P: [4.0, 0.5, 0.0, 0.5, 4.0, 0.0, 0.0, 0.0, 4.0]', 'P must be diagonal'),
    ('max_tilt: 30.0', 'max_tilt is not supported by the batch loop')])
def test_monte_carlo_refuses_what_the_batch_loop_lacks(tmp_path, capsys, line, message):
    from dftc_ros.sim import monte_carlo
    params = tmp_path / 'params.yaml'
    params.write_text(f'fts_controller:\n  ros__parameters:\n    {line}\n')
    code = monte_carlo.main(['--params-file', str(params), '--vehicles', '4',
                             '--out', str(tmp_path / 'out')])
    assert code == 2
    assert message in capsys.readouterr().err
