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

"""Typed settings: one checked, frozen object per node, made from the one parameter table."""

import dataclasses

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.laws import DiscreteFTSLaw, law_from, SampledContinuousFTSLaw
from dftc_ros.core.params import NODE_TABLES
from dftc_ros.core.settings import (
    ControllerSettings,
    NODE_SETTINGS,
    PlantSettings,
    TrajectorySettings,
)
from dftc_ros.core.simulate import Scenario
import numpy as np
import pytest


@pytest.mark.parametrize('node', sorted(NODE_TABLES))
def test_settings_have_one_field_per_table_entry_with_its_default(node):
    cls = NODE_SETTINGS[node]
    fields = {f.name: f.default for f in dataclasses.fields(cls)}
    assert fields == {name: spec.default for name, spec in NODE_TABLES[node].items()}
    assert cls().as_parameters() == fields


def test_settings_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ControllerSettings().beta = 1.0


@pytest.mark.parametrize('build, message', [
    (lambda: ControllerSettings(p=2.5), r"parameter 'p' = 2.5 is outside \(1, 2\)"),
    (lambda: ControllerSettings(P=(1.0, -1.0, 1.0)), r'gain P must be positive definite'),
    (lambda: ControllerSettings(P_r=(1.0, 2.0)), r"parameter 'P_r' has 2 elements; it needs "
                                                 r'1 or 3 or 9'),
    (lambda: ControllerSettings(max_tilt=10.0, gravity=(0.0, 0.0, 0.0)),
     r'max_tilt needs a nonzero gravity'),
    (lambda: ControllerSettings(world_frame=''), r"'world_frame' must not be empty"),
    (lambda: PlantSettings(mode='fast'), r"'mode' = 'fast' is not one of 'lockstep'"),
    (lambda: TrajectorySettings(preview_points=2), r"'preview_points' = 2 is outside"),
])
def test_a_bad_value_or_combination_is_refused_when_made(build, message):
    with pytest.raises(InvalidParameterError, match=message):
        build()


def test_integers_for_doubles_are_taken_as_doubles():
    settings = ControllerSettings(beta=1, gravity=[0, 0, 10])
    assert settings.beta == 1.0 and isinstance(settings.beta, float)
    assert settings.gravity == (0.0, 0.0, 10.0)


def test_a_change_is_a_new_checked_whole():
    settings = ControllerSettings()
    changed = settings.changed({'beta': 0.02, 'p': 1.5})
    assert (changed.beta, changed.p) == (0.02, 1.5)
    assert (settings.beta, settings.p) == (0.01, 1.2)       # the old one is untouched
    with pytest.raises(InvalidParameterError, match=r"parameter 'dt' is read-only while "
                                                    r'running'):
        settings.changed({'dt': 0.02})
    assert settings.changed({'dt': 0.02}, running=False).dt == 0.02
    with pytest.raises(InvalidParameterError, match=r"unknown parameter 'betta'; did you mean "
                                                    r"'beta'\?"):
        settings.changed({'betta': 0.02})


def test_from_parameters_ignores_ros_own_and_refuses_typos():
    settings = PlantSettings.from_parameters({'use_sim_time': True, 't_final': 2})
    assert settings.t_final == 2.0
    with pytest.raises(InvalidParameterError, match=r'lgvi_plant: unknown parameter '
                                                    r"'t_finale'; did you mean 't_final'"):
        PlantSettings.from_parameters({'t_finale': 2.0})


def test_scheme_picks_the_law_in_one_place():
    assert isinstance(law_from(ControllerSettings()), DiscreteFTSLaw)
    law = law_from(ControllerSettings(scheme='continuous', P_r=(1.0, 2.0, 3.0), max_thrust=50))
    assert isinstance(law, SampledContinuousFTSLaw)
    np.testing.assert_array_equal(law.gains.P_r, np.diag([1.0, 2.0, 3.0]))
    assert law.limits.max_thrust == 50.0


@pytest.mark.parametrize('plant, controller, message', [
    (PlantSettings(dt=0.02), ControllerSettings(), r'the nodes disagree on dt: lgvi_plant '
                                                   r'0.02 s, fts_controller 0.01 s'),
    (PlantSettings(dt=10.0, t_final=5.0), ControllerSettings(dt=10.0),
     r't_final = 5 s is less than one step of dt = 10 s'),
    (PlantSettings(initial_position=(2e4, 0.0, 0.0)), ControllerSettings(),
     r"initial_position \[20000.0, 0.0, 0.0\] is beyond the controller's position_limit"),
])
def test_a_scenario_whose_nodes_do_not_fit_is_refused(plant, controller, message):
    trajectory = TrajectorySettings(dt=plant.dt if plant.dt == 10.0 else 0.01)
    with pytest.raises(InvalidParameterError, match=message):
        Scenario(plant, controller, trajectory)


def test_gains_per_second_give_beta_and_kappa_that_scale_with_dt():
    for dt in (0.002, 0.01, 0.05):
        law = law_from(ControllerSettings(dt=dt, beta_rate=1.0, kappa_rate=4.18))
        assert law.gains.beta == pytest.approx(dt)
        assert law.gains.kappa == pytest.approx(4.18 * dt ** (3 - 2 / 1.2))
    at_paper = law_from(ControllerSettings(dt=0.01, beta_rate=1.0, kappa_rate=4.1775))
    assert (at_paper.gains.beta, at_paper.gains.kappa) == pytest.approx((0.01, 0.009), rel=1e-4)
    # the defaults are per second (issue 18): changing dt alone keeps the gains in seconds
    default = law_from(ControllerSettings(dt=0.05))
    assert (default.gains.beta, default.gains.kappa) == pytest.approx(
        (0.05, 4.18 * 0.05 ** (3 - 2 / 1.2)))
    raw = law_from(ControllerSettings(dt=0.05, beta_rate=0.0, kappa_rate=0.0))  # the paper's
    assert (raw.gains.beta, raw.gains.kappa) == (0.01, 0.009)
    with pytest.raises(InvalidParameterError, match=r"parameter 'beta_rate' = -1"):
        ControllerSettings(beta_rate=-1.0)
