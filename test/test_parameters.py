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

"""Start-up parameters and run-time changes, as the nodes check them, without rclpy.init."""

import re

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.laws import law_from
from dftc_ros.core.settings import ControllerSettings, PlantSettings
from dftc_ros.ros.parameters import as_declared_types, changed_settings, startup_values
import pytest
from rclpy.parameter import Parameter

YAML = """
/**:
  ros__parameters:
    robot_name: x500
    dt: 0.02
    qos_overrides:
      /odom:
        subscription:
          depth: 5
/**/fts_controller:
  ros__parameters:
    beta: 0.02
/uav1/fts_controller:
  ros__parameters:
    kappa: 0.5
lgvi_plant:
  ros__parameters:
    mass: 9.0
"""


@pytest.fixture
def params_file(tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text(YAML)
    return str(path)


def test_sections_apply_by_node_name_and_namespace(params_file):
    root = startup_values(['exe', '--ros-args', '--params-file', params_file], 'fts_controller')
    assert root.own == {'beta': 0.02}
    assert root.shared == {'robot_name': 'x500', 'dt': 0.02,
                           'qos_overrides./odom.subscription.depth': 5}
    uav1 = startup_values(['exe', '--ros-args', '-r', '__ns:=/uav1', '--params-file',
                           params_file], 'fts_controller')
    assert uav1.own == {'beta': 0.02, 'kappa': 0.5}
    plant = startup_values(['exe', '--ros-args', '--params-file', params_file], 'lgvi_plant')
    assert plant.own == {'mass': 9.0}


def test_dash_p_values_are_yaml_and_win_over_the_file(params_file):
    got = startup_values(['exe', '--ros-args', '--params-file', params_file, '-p', 'beta:=1',
                          '-p', 'P:=[1.0, 2.0, 3.0]', '--param', 'fts_controller:p:=1.5',
                          '-p', 'lgvi_plant:mass:=3.0', '--', 'beta:=7'], 'fts_controller')
    assert got.own == {'beta': 1, 'P': [1.0, 2.0, 3.0], 'p': 1.5}


def test_no_ros_args_gives_nothing():
    assert startup_values(['exe', '-p', 'beta:=1'], 'fts_controller').own == {}
    assert startup_values(None, 'fts_controller').own == {}


@pytest.mark.parametrize('text, message', [
    (None, "cannot be read: 'p.yaml' does not exist"),
    ('a: [1\n', 'not valid YAML'),
    ('- 1\n', 'expected "node_name: ros__parameters'),
    ('/**:\n  ros__parameters:\n    gravity: [0, 0, 9.81]\n', 'mixes types'),
])
def test_missing_or_malformed_params_file_is_one_line(tmp_path, text, message):
    path = tmp_path / 'p.yaml'
    if text is not None:
        path.write_text(text)
    with pytest.raises(InvalidParameterError, match=message) as error:
        startup_values(['exe', '--ros-args', '--params-file', str(path)], 'fts_controller')
    assert '\n' not in str(error.value)


def test_dash_p_without_a_value_is_refused():
    with pytest.raises(InvalidParameterError, match='expected name:=value'):
        startup_values(['exe', '--ros-args', '-p', 'beta'], 'fts_controller')


def param(name, value):
    return Parameter(name, value=value)


@pytest.mark.parametrize('name, value, reason', [
    ('p', 2.5, r"'p' = 2.5 is outside \(1, 2\)"),
    ('beta', -1.0, r"'beta' = -1 is outside \(0"),
    ('kappa', 0.0, r"'kappa' = 0 is outside \(0"),
    ('P', [1.0, 2.0], "'P' has 2 elements; it needs 1 or 3 or 9"),
    ('P', [-4.0], 'positive definite'),
    ('P', [1.0, 2.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], 'symmetric'),
    ('mass', 5.0, 'read-only'),
    ('dt', 0.02, 'read-only'),
    ('gravity', [0.0, 0.0, 1.0], 'read-only'),
    ('scheme', 'pid', "'scheme'"),
    ('beta', 'fast', "'beta' must be a number"),
    ('max_tilt', 90.0, r"'max_tilt' = 90 is outside \[0, 90\)"),
    ('betta', 0.02, "did you mean 'beta'"),
])
def test_invalid_change_is_refused_with_a_reason(name, value, reason):
    settings = ControllerSettings()
    result, change = changed_settings(settings, [param(name, value)], law_from)
    assert not result.successful
    assert change is None
    assert re.search(reason, result.reason), result.reason


def test_combination_refused_by_the_law_is_refused():
    settings = ControllerSettings(gravity=(0.0, 0.0, 0.0), max_tilt=0.0)
    result, change = changed_settings(settings, [param('max_tilt', 10.0)], law_from)
    assert not result.successful and 'nonzero gravity' in result.reason


def test_valid_change_gives_new_settings_and_its_law_once():
    settings = ControllerSettings(beta_rate=0.0)   # the raw β (the default is per second)
    built = []
    result, (new, law) = changed_settings(
        settings, [param('beta', 0.05), param('use_sim_time', True)],
        lambda s: built.append(s) or law_from(s))
    assert result.successful
    assert (new.beta, settings.beta) == (0.05, 0.01)
    assert built == [new] and law.gains.beta == 0.05


def test_integer_for_a_double_becomes_that_double():
    table = ControllerSettings.table
    beta, P, name = as_declared_types(table, [param('beta', 1), param('P', [4, 5, 6]),
                                              param('scheme', 'discrete')])
    assert (beta.type_, beta.value) == (Parameter.Type.DOUBLE, 1.0)
    assert (P.type_, list(P.value)) == (Parameter.Type.DOUBLE_ARRAY, [4.0, 5.0, 6.0])
    assert name.value == 'discrete'
    clock, = as_declared_types(PlantSettings.table, [param('clock_decimation', 10)])
    assert clock.type_ == Parameter.Type.INTEGER  # an integer parameter stays one


def test_a_number_written_as_text_for_a_double_becomes_that_double():
    # ros2 param set /fts_controller max_thrust 1e6 sends the string '1e6' (YAML 1.1)
    table = ControllerSettings.table
    thrust, bad, inf, frame = as_declared_types(table, [
        param('max_thrust', '1e6'), param('beta', 'fast'), param('kappa', 'inf'),
        param('world_frame', '12')])
    assert (thrust.type_, thrust.value) == (Parameter.Type.DOUBLE, 1e6)
    assert (bad.type_, bad.value) == (Parameter.Type.STRING, 'fast')     # refused later
    assert inf.type_ == Parameter.Type.STRING                            # not finite: refused
    assert (frame.type_, frame.value) == (Parameter.Type.STRING, '12')   # a string parameter
