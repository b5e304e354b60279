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
One parameter-file reader: ``dftc_ros.config`` against rcl and a real rclpy node, in-process.

Each file of the table goes through three readers: rcl itself (``rclpy.init`` with
``--params-file``, then a node that declares whatever it is given), ``config.read_sections``
with ``config.applies`` (the values a node gets), and the two ways the package turns a file
into settings: ``config.load_params`` (dftc_sim, dftc_bringup) and a node's start-up path
(``startup_values``, ``rclpy.init``, ``declare_settings`` on an rclpy node). They must agree:
the same files refused, the same values with the same types.
"""

from pathlib import Path

from dftc_ros.config import applies, load_params, parse_value, read_sections, write_params
from dftc_ros.core.errors import DftcError
from dftc_ros.core.settings import NODE_SETTINGS
from dftc_ros.ros.parameters import declare_settings, startup_values
import pytest
import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.node import Node

PAPER = Path(__file__).resolve().parents[1] / 'config' / 'paper_dt0p01.yaml'
OURS = ('fts_controller', 'lgvi_plant', 'trajectory_publisher')
ROS_OWN = {'use_sim_time', 'start_type_description_service'}


def section(name, body):
    return f'{name}:\n  ros__parameters:\n' + ''.join(f'    {line}\n' for line in body)


CASES = {
    'the paper case': (PAPER.read_text(), '/'),
    'a list mixing ints and doubles': (section('fts_controller', ['gravity: [0, 0, 9.81]']),
                                       '/'),
    'nested namespaces': ('uav1:\n  trajectory_publisher:\n    ros__parameters:\n'
                          '      dt: 0.02\n      radius_x: 0.5\n', '/uav1'),
    'nested namespaces, another vehicle': ('uav1:\n  fts_controller:\n    ros__parameters:\n'
                                           '      beta: 0.02\n', '/'),
    'the /** wildcard': (section('/**', ['dt: 0.02', 'robot_name: x500']), '/'),
    'a /*/name section in a namespace': (section('/*/fts_controller', ['beta: 0.03']),
                                         '/uav2'),
    'a /*/name section in the root': (section('/*/fts_controller', ['beta: 0.03']), '/'),
    'a later section wins': (section('fts_controller', ['beta: 0.02'])
                             + section('/**', ['beta: 0.03']), '/'),
    'an int for a double': (section('fts_controller', ['beta: 1', 'P: [1, 2, 3]']), '/'),
    'numbers as C reads them': (section('fts_controller', ['beta: 1e-2', 'max_tilt: 3e1',
                                                           'kappa: .5']), '/'),
    'an octal and a hex integer': (section('trajectory_publisher', ['preview_points: 010'])
                                   + section('lgvi_plant', ['clock_decimation: 0x10']), '/'),
    'rcl spellings of true and false': (section('/**', ['use_sim_time: yes'])
                                        + section('lgvi_plant', ['use_sim_time: Off']), '/'),
    'a quoted number is text': (section('fts_controller', ['beta: "0.01"']), '/'),
    'a nan': (section('fts_controller', ['beta: .nan']), '/'),
    'no value': (section('fts_controller', ['beta:']), '/'),
    'an alias': (section('fts_controller', ['beta: &b 0.02', 'kappa: *b']), '/'),
    'a value before ros__parameters': ('fts_controller:\n  beta: 0.02\n', '/'),
    'a bad node name': (section('/uav*/fts_controller', ['beta: 0.02']), '/'),
    'an unknown key in its own section': (section('fts_controller', ['betta: 0.02']), '/'),
    'a nested parameter map': (section('/**', ['qos_overrides:', '  /odom:',
                                               '    subscription:', '      depth: 5']), '/'),
}


def typed(value):
    """Return a value with its type, comparable even when it is nan: ('float', 'nan')."""
    if isinstance(value, (bool, int, float, str)):
        return type(value).__name__, repr(value)
    return 'list', [typed(v) for v in value]       # a list, or rclpy's array.array


def rcl_values(path, name, namespace):
    """Return what rcl gives node ``namespace/name`` from ``path``: {key: value} or 'refused'."""
    context = Context()
    try:
        rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context)
    except RuntimeError:         # rclpy's RCLError: rcl could not parse the file
        return 'refused'
    try:
        node = Node(name, namespace=namespace, context=context, enable_rosout=False,
                    start_parameter_services=False,
                    automatically_declare_parameters_from_overrides=True)
        values = {key: typed(p.value) for key, p in node.get_parameters_by_prefix('').items()}
        node.destroy_node()
        return values
    finally:
        rclpy.try_shutdown(context=context)


def config_values(path, name, namespace):
    """Return what ``config``'s reader gives the same node, typed the same way, or 'refused'."""
    try:
        sections = read_sections(path)
    except DftcError:
        return 'refused'
    values = {}
    for key, given in sections.items():
        if applies(key, namespace.rstrip('/') + '/' + name):
            values.update(given)
    return {key: typed(value) for key, value in values.items()}


def node_settings(path, name, namespace):
    """Return the settings a node of ours starts with (runner.run_node's steps)."""
    argv = ['--ros-args', '--params-file', str(path), '-r', f'__ns:={namespace}']
    context = Context()
    try:
        startup = startup_values(['exe', *argv], name)
        rclpy.init(args=argv, context=context)
    except (DftcError, RuntimeError):
        return 'refused'
    try:
        node = Node(name, context=context, enable_rosout=False, start_parameter_services=False)
        try:
            return declare_settings(node, NODE_SETTINGS[name], startup)
        except (DftcError, ParameterException):
            return 'refused'
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def loaded_settings(path, namespace):
    try:
        return load_params(path, warn=None, namespace=namespace)
    except DftcError:
        return 'refused'


@pytest.mark.parametrize('text, namespace', CASES.values(), ids=CASES)
def test_config_reads_a_file_as_rcl_and_the_nodes_do(tmp_path, text, namespace):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    for name in OURS:
        rcl = rcl_values(path, name, namespace)
        ours = config_values(path, name, namespace)
        if rcl != 'refused':
            rcl = {k: v for k, v in rcl.items() if k not in ROS_OWN or k in ours}
        assert ours == rcl, name
    loaded = loaded_settings(path, namespace)       # all nodes, or the file refused
    started = {name: node_settings(path, name, namespace) for name in OURS}
    if loaded == 'refused':
        assert 'refused' in started.values()
    else:
        assert {name: loaded[name] for name in OURS} == started


def test_the_cases_cover_both_verdicts_and_every_type(tmp_path):
    verdicts, types = set(), set()
    for text, namespace in CASES.values():
        path = tmp_path / 'params.yaml'
        path.write_text(text)
        values = config_values(path, 'fts_controller', namespace)
        verdicts.add(values == 'refused')
        types |= set() if values == 'refused' else {kind for kind, _ in values.values()}
    assert verdicts == {True, False}
    assert {'bool', 'int', 'float', 'str', 'list'} <= types


@pytest.mark.parametrize('text, message', [
    ('', 'expected "node_name: ros__parameters'),
    (section('fts_controler', ['beta: 0.02']), "unknown node 'fts_controler'"),
])
def test_config_is_stricter_than_rcl_only_where_a_typo_would_pass(tmp_path, text, message):
    """An empty file and a node name that is not ours: rcl passes them by, dftc_sim refuses."""
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    assert rcl_values(path, 'fts_controller', '/') != 'refused'
    with pytest.raises(DftcError, match=message):
        load_params(path, warn=None)


def test_bringup_checks_each_namespace_as_its_nodes_read_the_file(tmp_path, capsys):
    from dftc_ros.sim.bringup import main
    path = tmp_path / 'params.yaml'
    path.write_text('uav2:\n  fts_controller:\n    ros__parameters:\n      beta: -1.0\n')
    assert main(['--namespace', 'uav1', '--namespace', 'uav2', '--params-file', str(path),
                 '--nodes', 'fts_controller', '--domain', '0', '--restarts', '-1']) == 2
    assert "'beta' = -1 is outside" in capsys.readouterr().err


#: Corners of rcl's rules, for a node 'fts' of ours or not: (file, node name, namespace).
CORNERS = [
    ('fts:\n  ros__parameters:\n    a: 1.0\n  other:\n    ros__parameters:\n'
     '      b: 2.0', 'fts', '/'),
    ('fts:\n  other:\n    ros__parameters:\n      b: 2.0\n'
     '  ros__parameters:\n    a: 1.0', 'fts', '/'),
    ('fts:\n  other:\n    ros__parameters:\n      b: 2.0\n'
     '  ros__parameters:\n    a: 1.0', 'other', '/fts'),
    ('fts:\n  ros__parameters: []\n', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: 1.0\n  x: 5', 'fts', '/'),
    ('/**/uav1/*:\n  ros__parameters:\n    a: 1.0', 'fts', '/uav1'),
    ('/uav1/**:\n  ros__parameters:\n    a: 1.0', 'fts', '/uav1'),
    ('/*/fts:\n  ros__parameters:\n    a: 1.0', 'fts', '/'),
    ('/**/fts:\n  ros__parameters:\n    a: 1.0', 'fts', '/a/b/c'),
    ('fts:\n  ros__parameters:\n    a: 1.0\nfts2:\n  ros__parameters:\n'
     '    a: 2.0\nfts:\n  ros__parameters:\n    a: 3.0\n    b: 1', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: 1.0\n/**:\n  ros__parameters:\n'
     '    a: 2.0\nfts:\n  ros__parameters:\n    a: 3.0', 'fts', '/'),
    ("fts:\n  ros__parameters:\n    a: [1, 2]\n    b: ['x', y]\n"
     '    c: [true, no]\n    d: []', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a:\n      - 1.5\n      - 2.5', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: |\n      5\n    b: >-\n      6', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: !!float 5\n    b: !!str true\n'
     '    c: !custom 7', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: 0x7fffffffffffffff\n'
     '    b: 0x8000000000000000\n    c: -9223372036854775808\n    d: 1e-310', 'fts', '/'),
    ('---\nfts:\n  ros__parameters:\n    a: 1.0\n---\nfts:\n'
     '  ros__parameters:\n    b: 2.0', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    1: 2.0\n    true: 3', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: {b: {c: 1}}\n    a.b.d: 2', 'fts', '/'),
    ('_fts:\n  ros__parameters:\n    a: 1.0', '_fts', '/'),
    ('fts:\n  ros__parameters:\n    a: 1.0\n  ros__parameters:\n    b: 2.0', 'fts', '/'),
    ('/:\n  fts:\n    ros__parameters:\n      a: 1.0', 'fts', '/'),
    ('uav1//fts:\n  ros__parameters:\n    a: 1.0', 'fts', '/uav1'),
    ('fts:\n  ros__parameters:\n    a: 1.0\n  sub:\n    x: 1', 'fts', '/'),
    ('fts: {ros__parameters: {a: 1.0}}', 'fts', '/'),
    ('? [a]\n: 1', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: [1.0, ]\n', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: -\n', 'fts', '/'),
    ('fts:\n  ros__parameters:\n    a: 1.0\n    ? b\n', 'fts', '/'),
    ("fts:\n  ros__parameters:\n    ''  : 1.0\n", 'fts', '/'),
    ('Fts9:\n  ros__parameters:\n    a: +.INF\n    b: -.Inf\n    c: .NaN\n'
     "    d: -nan\n    e: 1e5\n    f: +1\n    g: ' '", 'Fts9', '/'),
]


@pytest.mark.parametrize('text, name, namespace', CORNERS)
def test_config_reads_the_corners_of_rcl_s_rules_as_rcl_does(tmp_path, text, name, namespace):
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    ours = config_values(path, name, namespace)
    rcl = rcl_values(path, name, namespace)
    if rcl != 'refused':
        rcl = {k: v for k, v in rcl.items() if k not in ROS_OWN or k in ours}
    assert ours == rcl


def rcl_dash_p(text):
    """Return what rcl makes of ``-p a:=text``: typed(value), or 'refused'."""
    context = Context()
    try:
        rclpy.init(args=['--ros-args', '-p', f'a:={text}'], context=context)
    except RuntimeError:
        return 'refused'
    try:
        node = Node('fts', context=context, enable_rosout=False,
                    start_parameter_services=False,
                    automatically_declare_parameters_from_overrides=True)
        value = typed(node.get_parameter('a').value)
        node.destroy_node()
        return value
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('text', ['1', '1e-2', '010', '0x1F', 'yes', 'Off', '"0.5"', 'x y',
                                  '[1, 2]', '[0.0, 9.81]', '[0, 9.81]', '.inf', '1e400'])
def test_a_dash_p_value_is_typed_as_rcl_types_it(text):
    try:
        ours = typed(parse_value(text, '-p'))
    except DftcError:
        ours = 'refused'
    assert ours == rcl_dash_p(text)


def test_dftc_sim_reads_the_file_as_the_nodes_in_its_namespace_would(tmp_path, capsys):
    from dftc_ros.sim.cli import main
    path = tmp_path / 'params.yaml'
    path.write_text('uav1:\n  fts_controller:\n    ros__parameters:\n      beta: -1.0\n')
    args = ['--offline', '--params-file', str(path), '--t-final', '0.1', '--no-plots']
    assert main([*args, '--namespace', '/uav1', '--out', str(tmp_path / 'a')]) == 2
    assert "'beta' = -1 is outside" in capsys.readouterr().err
    assert main([*args, '--out', str(tmp_path / 'b')]) == 0      # not a root node's section


@pytest.mark.parametrize('frame', ['odom', '1e3', '010', 'on', 'nan'])
def test_a_written_file_reads_back_the_same_settings_through_rcl(tmp_path, frame):
    # dftc_sim writes the file its nodes read: text that rcl would type as a number or a
    # bool is quoted
    params = load_params(PAPER, warn=None)
    params['fts_controller'] = params['fts_controller'].changed({'world_frame': frame},
                                                                running=False)
    path = tmp_path / 'params.yaml'
    write_params(params, path)
    assert load_params(path, warn=None) == params
    assert rcl_values(path, 'fts_controller', '/')['world_frame'] == typed(frame)
