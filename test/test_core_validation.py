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
Bad input to the core raises a ``ValueError`` subclass that names the value and the rule.

Also: the parameter YAML files, the singular points of the laws, and thrust clipping.
"""

import math
from pathlib import Path

from dftc_ros.config import load_params
from dftc_ros.core.errors import DftcError, InvalidParameterError, InvalidStateError, PreviewError
from dftc_ros.core.laws import (
    ContinuousGains,
    DiscreteFTSLaw,
    DiscreteGains,
    law_from,
    Limits,
    SampledContinuousFTSLaw,
)
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.plant import LGVIPlant
from dftc_ros.core.settings import NODE_SETTINGS
from dftc_ros.core.simulate import simulate
from dftc_ros.core.timing import dt_nanoseconds, sample_index
from dftc_ros.core.trajectory import Circle, Helix, Hover, ReferencePoint
import numpy as np
import pytest

CONFIG = Path(__file__).resolve().parents[1] / 'config'
NAN, INF = math.nan, math.inf
ENU, PAPER = (0.0, 0.0, -9.81), (0.0, 0.0, 9.81)


def test_every_core_error_is_a_value_error():
    for kind in (InvalidParameterError, InvalidStateError, PreviewError):
        assert issubclass(kind, DftcError)
        assert issubclass(kind, ValueError)


# gains ------------------------------------------------------------------------------------

@pytest.mark.parametrize('gain', [DiscreteGains, ContinuousGains])
@pytest.mark.parametrize('value, message', [
    ((1.0, -2.0, 1.0), r'gain P(_r)? must be positive definite, got \[1.0, 0.0, 0.0, 0.0, -2.0'),
    ((1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0), r'positive definite.*minors 1, -3, -3'),
    ((0.0,), r'positive definite, got \[0.0'),
    ((1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), r'must be symmetric, got \[1.0, 0.5, 0.0'),
    ((1.0, 2.0), r'needs 1, 3 or 9 values \(scalar, diagonal, 3x3\), got 2'),
    ((1.0,) * 4, r'got 4'),
    ((1.0, NAN, 1.0), r'must be finite, got \[1.0, nan, 1.0\]'),
    ((1.0, INF, 1.0), r'must be finite, got \[1.0, inf, 1.0\]'),
    ('four', r"must be numbers, got 'four'"),
])
def test_bad_gain_matrix_is_refused(gain, value, message):
    name = 'P' if gain is DiscreteGains else 'P_r'
    with pytest.raises(InvalidParameterError, match=message) as caught:
        gain(value)
    assert f'gain {name} ' in str(caught.value)


def test_full_spd_matrix_is_accepted():
    matrix = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 2.0]])
    np.testing.assert_array_equal(DiscreteGains(matrix.reshape(-1)).P, matrix)
    np.testing.assert_array_equal(DiscreteGains(matrix.tolist()).P, matrix)
    np.testing.assert_array_equal(DiscreteGains((1.0, 2.0, 3.0)).P, np.diag([1.0, 2.0, 3.0]))


def test_one_gain_per_vehicle_is_checked_per_vehicle():
    gains = DiscreteGains(np.array([[1.0, 2.0, 3.0], [4.0, 4.0, 4.0]]), [0.01, 0.02])
    assert gains.P.shape == (2, 3, 3) and gains.beta.tolist() == [0.01, 0.02]
    with pytest.raises(InvalidParameterError, match=r"vehicle 1: parameter 'beta' = -1"):
        DiscreteGains(4.0, [0.01, -1.0])
    with pytest.raises(InvalidParameterError, match=r'gain P of vehicle 1 must be positive'):
        DiscreteGains(np.array([[1.0, 2.0, 3.0], [1.0, -1.0, 1.0]]))


@pytest.mark.parametrize('build, message', [
    (lambda: DiscreteGains(beta=0.0), r"parameter 'beta' = 0 is outside \(0, 1e\+06\]"),
    (lambda: DiscreteGains(beta=-0.5), r"parameter 'beta' = -0.5 is outside \(0"),
    (lambda: DiscreteGains(beta=NAN), r"parameter 'beta' must be finite, got nan"),
    (lambda: DiscreteGains(beta=True), r"parameter 'beta' must be a number, got True"),
    (lambda: DiscreteGains(kappa=0.0), r"parameter 'kappa' = 0 is outside \(0"),
    (lambda: DiscreteGains(kappa=-1e-3), r"parameter 'kappa' = -0.001 is outside"),
    (lambda: ContinuousGains(kappa_t=0.0), r"parameter 'kappa_t' = 0 is outside \(0"),
    (lambda: ContinuousGains(kappa_t=-2.0), r"parameter 'kappa_t' = -2 is outside"),
    (lambda: DiscreteGains(p=1.0), r"parameter 'p' = 1 is outside \(1, 2\)"),
    (lambda: DiscreteGains(p=2.0), r"parameter 'p' = 2 is outside \(1, 2\)"),
    (lambda: DiscreteGains(p=0.5), r"parameter 'p' = 0.5 is outside \(1, 2\)"),
    (lambda: DiscreteGains(p=2.5), r"parameter 'p' = 2.5 is outside \(1, 2\)"),
    (lambda: ContinuousGains(p=1.0), r"parameter 'p' = 1 is outside \(1, 2\)"),
    (lambda: ContinuousGains(p=INF), r"parameter 'p' must be finite, got inf"),
])
def test_bad_scalar_gain_is_refused(build, message):
    with pytest.raises(InvalidParameterError, match=message):
        build()


def test_exponent_just_inside_the_open_interval_is_accepted():
    assert DiscreteGains(p=math.nextafter(1.0, 2.0)).p > 1.0
    assert ContinuousGains(p=math.nextafter(2.0, 1.0)).p < 2.0


# model ------------------------------------------------------------------------------------

@pytest.mark.parametrize('build, message', [
    (lambda: VehicleModel(dt=0.0), r"parameter 'dt' = 0 is outside \(0, 10\]"),
    (lambda: VehicleModel(dt=-0.01), r"parameter 'dt' = -0.01 is outside \(0, 10\]"),
    (lambda: VehicleModel(dt=NAN), r"parameter 'dt' must be finite, got nan"),
    (lambda: VehicleModel(mass=0.0), r"parameter 'mass' = 0 is outside \(0, 10000\]"),
    (lambda: VehicleModel(mass=-4.0), r"parameter 'mass' = -4 is outside \(0"),
    (lambda: VehicleModel(gravity=(0.0, 0.0, INF)), r"parameter 'gravity'\[2\] must be finite"),
    (lambda: VehicleModel(gravity=(0.0, 9.81)), r"parameter 'gravity' has 2 elements; it "
                                                r'needs 3'),
    (lambda: DiscreteFTSLaw(VehicleModel(), DiscreteGains(), Limits(max_thrust=-1.0)),
     r"parameter 'max_thrust' = -1 is outside \[0"),
])
def test_bad_model_is_refused(build, message):
    with pytest.raises(InvalidParameterError, match=message):
        build()


# states and references --------------------------------------------------------------------

@pytest.mark.parametrize('position, velocity, message', [
    ((NAN, 0.0, 0.0), (0.0, 0.0, 0.0), r'position is not finite: \(nan, 0.0, 0.0\)'),
    ((0.0, -INF, 0.0), (0.0, 0.0, 0.0), r'position is not finite: \(0.0, -inf, 0.0\)'),
    ((0.0, 0.0, 0.0), (0.0, INF, 0.0), r'velocity is not finite: \(0.0, inf, 0.0\)'),
    ((0.0, 0.0, 0.0), (0.0, 0.0, NAN), r'velocity is not finite'),
    ((0.0, 0.0), (0.0, 0.0, 0.0), r'position must be 3 numbers, got \(0.0, 0.0\)'),
    ((2e6, 0.0, 0.0), (0.0, 0.0, 0.0), r'position = \(2e\+06, 0, 0\) exceeds the limit 1e\+06'),
])
def test_bad_state_is_refused(position, velocity, message):
    with pytest.raises(InvalidStateError, match=message):
        State(position, velocity)


@pytest.mark.parametrize('build, message', [
    (lambda: Hover((NAN, 0.0, 0.0)), r"parameter 'centre'\[0\] must be finite, got nan"),
    (lambda: Hover((0.0, INF, 0.0)), r"parameter 'centre'\[1\] must be finite, got inf"),
    (lambda: Helix(centre=(0.0, INF, 0.0)), r"parameter 'centre'\[1\] must be finite, got inf"),
    (lambda: Helix(radius_x=NAN), r"parameter 'radius_x' must be finite, got nan"),
    (lambda: Helix(climb_rate=-INF), r"parameter 'climb_rate' must be finite, got -inf"),
    (lambda: Helix(omega=INF), r"parameter 'omega' must be finite, got inf"),
    (lambda: Circle(radius=NAN), r"parameter 'radius' must be finite, got nan"),
])
def test_non_finite_reference_is_refused(build, message):
    with pytest.raises(DftcError, match=message):
        build()


@pytest.mark.parametrize('law', [
    DiscreteFTSLaw(VehicleModel(4.0, 0.01, PAPER), DiscreteGains()),
    SampledContinuousFTSLaw(VehicleModel(4.0, 0.01, PAPER), ContinuousGains())])
@pytest.mark.parametrize('bad', [NAN, INF, -INF])
@pytest.mark.parametrize('index', [0, 1, 2])
def test_non_finite_point_in_a_hand_built_preview_raises_not_returns(law, bad, index):
    # A Preview built by hand is not checked point by point (the ROS conversions and the
    # trajectories check theirs); the law still refuses to return a non-finite force.
    zero = np.zeros(3)
    points = [ReferencePoint(zero, zero, zero)] * 3
    if law.preview_points == 1:       # continuous: b_d, v_d or a_d at t_k is bad
        fields = [zero] * 3
        fields[index] = np.array((bad, 0.0, 0.0))
        points[0] = ReferencePoint(*fields)
    else:                             # discrete: b^d at t_k, t_{k+1} or t_{k+2} is bad
        points[index] = ReferencePoint(np.array((bad, 0.0, 0.0)), zero, zero)
    with pytest.raises(InvalidStateError, match=r'law gave a non-finite force \['):
        law.force((1.0, 0.0, 0.0), zero, tuple(points))


def test_preview_shorter_than_the_law_needs_is_refused():
    b, v = (1.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    discrete = DiscreteFTSLaw(VehicleModel(), DiscreteGains())
    with pytest.raises(PreviewError, match=r'preview has 2 points; the discrete law needs 3'):
        discrete.force(b, v, Helix().preview(0, 0.01, 2))
    continuous = SampledContinuousFTSLaw(VehicleModel(), ContinuousGains())
    with pytest.raises(PreviewError, match=r'preview has 0 points; the continuous law needs 1'):
        continuous.force(b, v, ())


@pytest.mark.parametrize('dt', [0.0, -0.01, NAN])
def test_preview_step_must_be_positive(dt):
    with pytest.raises(InvalidParameterError, match=r'preview dt must be positive, got'):
        Helix().preview(0, dt, 3)


def test_a_stamp_off_the_grid_is_refused():
    dt_ns = dt_nanoseconds(0.01)
    assert sample_index(30_000_000, dt_ns) == 3
    assert sample_index(30_000_009, dt_ns) == 3       # within Δt/1000
    with pytest.raises(PreviewError, match=r'stamp 0.015000000 s is not on the Δt = 0.01 s'):
        sample_index(15_000_000, dt_ns)


# parameter files --------------------------------------------------------------------------

def write(tmp_path, text: str) -> Path:
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    return path


def paper_text() -> str:
    return (CONFIG / 'paper_dt0p01.yaml').read_text()


def test_bundled_files_load(tmp_path):
    for path in sorted(CONFIG.glob('*.yaml')):
        params = load_params(path)
        assert set(params) == set(NODE_SETTINGS)   # every node, defaults filled in
        law_from(params['fts_controller'])


def test_a_typo_in_a_section_names_the_closest_parameter(tmp_path):
    path = write(tmp_path, paper_text().replace('    beta: 0.01\n', '    betta: 0.01\n', 1))
    with pytest.raises(InvalidParameterError, match=r"unknown parameter 'betta'; did you mean "
                                                    r"'beta'\?"):
        load_params(path)


@pytest.mark.parametrize('old, new, message', [
    ('    beta: 0.01\n', '    betta: 0.01\n', r"fts_controller: unknown parameter 'betta'"),
    ('fts_controller:\n', 'fts_controler:\n', (r"unknown node '(/\*\*/)?fts_controler'; "
                                               r'expected one of lgvi_plant, fts_controller')),
    ('    beta: 0.01\n', '    beta: -0.01\n', r"parameter 'beta' = -0.01 is outside \(0"),
    ('    p: 1.2\n', '    p: 2.0\n', r"parameter 'p' = 2 is outside \(1, 2\)"),
    ('    p: 1.2\n', '    p: fast\n', r"parameter 'p' must be a number, got 'fast'"),
    ('    P: [4.0]\n', '    P: [4.0, 1.0]\n', r"parameter 'P' has 2 elements; it needs 1 or 3 "
                                              r'or 9'),
    ('    P: [4.0]\n', '    P: [1.0, -2.0, 1.0]\n', r'gain P must be positive definite'),
    ('    mass: 4.0\n', '    mass: 0.0\n', r"parameter 'mass' = 0 is outside"),
    ('    dt: 0.01\n', '    dt: -0.01\n', r"parameter 'dt' = -0.01 is outside"),
    ('    scheme: discrete\n', '    scheme: fancy\n', r"parameter 'scheme' = 'fancy' is not "
                                                      r"one of 'discrete', 'continuous'"),
    ('    type: helix\n', '    type: spiral\n', r"parameter 'type' = 'spiral' is not one of"),
    ('    gravity: [0.0, 0.0, 9.81]\n', '    gravity: [0.0, 0.0, .nan]\n',
     r"parameter 'gravity'\[2\] must be finite, got nan"),
])
def test_bad_parameter_file_is_refused(tmp_path, old, new, message):
    text = paper_text()
    assert old in text
    path = write(tmp_path, text.replace(old, new, 1))
    with pytest.raises(InvalidParameterError, match=message):
        load_params(path)


def test_parameter_file_errors_name_the_file(tmp_path):
    path = write(tmp_path, paper_text().replace('    beta: 0.01\n', '    beta: 0.0\n'))
    with pytest.raises(InvalidParameterError, match=str(path).replace('.', r'\.')):
        load_params(path)


@pytest.mark.parametrize('text, message', [
    ('- just\n- a list\n', r'expected "node_name: ros__parameters: \.\.\."'),
    ('', r'expected "node_name: ros__parameters: \.\.\."'),
    ('fts_controller:\n  beta: 0.01\n', r"section 'fts_controller' has no ros__parameters"),
    ('fts_controller:\n  ros__parameters: [1, 2]\n',
     r"ros__parameters of 'fts_controller' must map names to values, got \[1, 2\]"),
    ('1:\n  ros__parameters:\n    beta: 0.01\n', r'node name 1 is not a string'),
    ('fts_controller: [unclosed\n',
     r"not valid YAML: expected ',' or '\]', but got '<stream end>' at line 2, column 1$"),
])
def test_malformed_parameter_file_is_refused(tmp_path, text, message):
    with pytest.raises(InvalidParameterError, match=message) as caught:
        load_params(write(tmp_path, text))
    assert '\n' not in str(caught.value)


def test_unreadable_parameter_file_is_refused(tmp_path):
    with pytest.raises(InvalidParameterError, match=r'cannot be read: Is a directory'):
        load_params(tmp_path)
    path = tmp_path / 'latin1.yaml'
    path.write_bytes(b'fts_controller:\n  ros__parameters:\n    beta: 0.01  # caf\xe9\n')
    with pytest.raises(InvalidParameterError, match=r"'.*latin1\.yaml' is not UTF-8 text"):
        load_params(path)


def test_missing_parameter_file_is_refused(tmp_path):
    with pytest.raises(InvalidParameterError, match=r"'.*nowhere\.yaml' does not exist"):
        load_params(tmp_path / 'nowhere.yaml')


def test_wildcard_section_feeds_every_node_that_declares_the_name(tmp_path):
    path = write(tmp_path, '/**:\n  ros__parameters:\n    dt: 0.05\n    mass: 2.0\n')
    params = load_params(path)
    assert params['lgvi_plant'].dt == params['fts_controller'].dt == 0.05
    assert params['trajectory_publisher'].dt == 0.05
    assert params['lgvi_plant'].mass == params['fts_controller'].mass == 2.0


# singular points --------------------------------------------------------------------------

@pytest.mark.parametrize('gravity', [ENU, PAPER])
@pytest.mark.parametrize('dt', [0.01, 0.1])
def test_hover_at_the_setpoint_at_rest_gives_the_hover_force(gravity, dt):
    # b̃_k = 0, b̃_{k+1} = 0, l_k = 0: every denominator of eqs. (16), (27) vanishes.
    model = VehicleModel(4.0, dt, gravity)
    setpoint = (0.3, -1.2, 2.0)
    state, preview = State(setpoint, (0.0, 0.0, 0.0)), Hover(setpoint).preview(0, dt, 3)
    for law in (DiscreteFTSLaw(model, DiscreteGains()),
                SampledContinuousFTSLaw(model, ContinuousGains())):
        command = law.force(state.position, state.velocity, preview)
        assert np.isfinite(command.force).all()
        np.testing.assert_allclose(command.force, model.hover_force, rtol=1e-15, atol=1e-12)
        assert command.lyapunov == 0.0
        assert command.lyapunov_next == 0.0
    # ... and the vehicle stays there.
    run = simulate(DiscreteFTSLaw(model, DiscreteGains()), LGVIPlant(model), Hover(setpoint),
                   state, 20 * dt)
    assert not run.diverged
    assert np.abs(run.position_error).max() <= 1e-15


def test_start_on_the_helix_gives_the_feed_forward_force():
    # b_0 = b^d_0 and v_0 = (b^d_1 - b^d_0)/Δt: b̃_0 = b̃_1 = 0 and l_0 = 0; the force is the
    # pure feed-forward m (b^d_2 - 2 b^d_1 + b^d_0)/Δt² - m g.
    model, helix = VehicleModel(4.0, 0.05, PAPER), Helix()
    d0, d1, d2 = (p.position for p in helix.preview(0, 0.05, 3))
    command = DiscreteFTSLaw(model, DiscreteGains()).force(d0, (d1 - d0) / 0.05,
                                                           helix.preview(0, 0.05, 3))
    feed_forward = 4.0 * ((d2 - 2 * d1 + d0) / 0.05 ** 2 - np.array(PAPER))
    np.testing.assert_allclose(command.force, feed_forward, rtol=1e-12, atol=1e-9)
    assert command.lyapunov == 0.0


def singular_start(name: str, dt: float):
    """Return (initial state, trajectory) of way ``name`` to meet b̃_k = 0 with b̃_{k+1} ≠ 0."""
    helix = Helix()
    d0, d1 = (p.position for p in helix.preview(0, dt, 2))
    return {
        # on the helix with its discrete velocity: b̃_k = 0 exactly until, at t = 0.5 s,
        # rounding leaves b̃_k = 0 but b̃_{k+1} ~ 1e-17 m
        'flying exactly on the helix': (State(d0, (d1 - d0) / dt), helix),
        # initial_position = the helix start (0, 0.6, 0), at rest: b̃_0 = 0, b̃_1 = -Δt v^d_0
        'at rest on the helix start': (State(d0, (0.0, 0.0, 0.0)), helix),
        # passing through a hover setpoint at 1 m/s: b̃_0 = 0, b̃_1 = Δt v_0
        'through the setpoint at 1 m/s': (State((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
                                          Hover((0.0, 0.0, 0.0))),
    }[name]


@pytest.mark.parametrize('dt, t_final', [(0.01, 10.0), (0.05, 30.0)])
@pytest.mark.parametrize('name', ['flying exactly on the helix', 'at rest on the helix start',
                                  'through the setpoint at 1 m/s'])
def test_zero_position_error_with_motion_gives_a_sane_force(name, dt, t_final):
    model = VehicleModel(4.0, dt, PAPER)
    state, trajectory = singular_start(name, dt)
    run = simulate(DiscreteFTSLaw(model, DiscreteGains()), LGVIPlant(model), trajectory, state,
                   t_final)
    assert not run.diverged, run.reason
    assert np.linalg.norm(run.force, axis=1).max() < 200.0
    assert np.linalg.norm(run.position_error[-1]) <= 1e-9


# thrust clipping --------------------------------------------------------------------------

@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
def test_max_thrust_clips_and_flags(scheme):
    model = VehicleModel(4.0, 0.01, PAPER)
    state, preview = State((1.0, 0.0, 0.0), (0.0, 0.0, 0.0)), Helix().preview(0, 0.01, 3)
    make = {'discrete': lambda limit: DiscreteFTSLaw(model, DiscreteGains(), Limits(limit)),
            'continuous': lambda limit: SampledContinuousFTSLaw(model, ContinuousGains(),
                                                                Limits(limit))}[scheme]
    free = make(0.0).force(state.position, state.velocity, preview)
    assert not free.saturated
    wanted = np.array(free.force)
    # the vertical first (issue 18): a limit between the part against gravity and ‖F‖
    # keeps that part, the horizontal is shrunk along itself
    up = -np.asarray(PAPER) / np.linalg.norm(PAPER)
    assert 0.0 < wanted @ up < np.linalg.norm(wanted)
    limit = 0.5 * (wanted @ up + np.linalg.norm(wanted))
    clipped = make(limit).force(state.position, state.velocity, preview)
    assert clipped.saturated
    np.testing.assert_allclose(np.linalg.norm(clipped.force), limit, rtol=1e-14)
    np.testing.assert_allclose(clipped.force @ up, wanted @ up, rtol=1e-14)
    horizontal = clipped.force - (clipped.force @ up) * up
    wanted_horizontal = wanted - (wanted @ up) * up
    np.testing.assert_allclose(horizontal / np.linalg.norm(horizontal),
                               wanted_horizontal / np.linalg.norm(wanted_horizontal), rtol=1e-12)
    loose = make(2.0 * np.linalg.norm(wanted)).force(state.position, state.velocity, preview)
    assert not loose.saturated
    np.testing.assert_array_equal(loose.force, free.force)


def test_clipping_is_recorded_in_a_run():
    model = VehicleModel(4.0, 0.01, PAPER)
    run = simulate(DiscreteFTSLaw(model, DiscreteGains(), Limits(41.0)), LGVIPlant(model),
                   Helix(), State((1.0, 0.0, 0.0), (0.0, 0.0, 0.0)), 5.0)
    thrust = np.linalg.norm(run.force, axis=1)
    assert run.saturated.any() and not run.saturated.all()
    assert thrust.max() <= 41.0 * (1 + 1e-12)
    np.testing.assert_allclose(thrust[run.saturated], 41.0, rtol=1e-12)
    assert np.all(thrust[~run.saturated] <= 41.0)
