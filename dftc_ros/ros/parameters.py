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
A node's parameters the Jazzy way: declared from the table, one settings object, checked once.

A node calls :func:`declare_settings` once: every entry of its table is declared with its
:func:`descriptor`, the declared values become the node's settings object
(``core.settings``), and start-up keys that its table does not know stop it. At run time the
node validates a change in its on-set callback with :func:`changed_settings` and applies the
result in its post-set callback; :func:`as_declared_types` (a pre-set callback) lets an
integer stand for a double, as ``ros2 param set /fts_controller beta 1`` sends it.

Start-up keys are read from the node's own command line by :func:`startup_values`, not from
rclpy's private state, with the reader of ``dftc_ros.config`` (rcl's rules): the sections of
a ``--params-file`` that rcl gives a node (``config.applies``: its name, ``uav1:
fts_controller:`` nesting, ``*`` and ``/**``) are its *own* sections, as are ``-p key:=value``
and ``-p name:key:=value``, unless they name no node (``/**``, ``/uav1/*``: *shared*
sections). In its own section or ``-p`` a key its table does not know stops the node, naming
the closest known key; in a shared section it is left to ROS, which accepts such keys
(``robot_name``, ``qos_overrides.*``), with a warning when it looks like a typo of a
parameter of ours (``core.params.wildcard_typo``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

from dftc_ros.config import applies, is_wildcard, parse_value, read_sections
from dftc_ros.core.errors import DftcError, InvalidParameterError
from dftc_ros.core.params import (
    BOOL,
    DOUBLE,
    DOUBLE_ARRAY,
    INTEGER,
    ParamSpec,
    ROS_PARAMETERS,
    STRING,
    unknown_parameter,
    wildcard_typo,
)
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

_TYPES = {DOUBLE: ParameterType.PARAMETER_DOUBLE,
          DOUBLE_ARRAY: ParameterType.PARAMETER_DOUBLE_ARRAY,
          STRING: ParameterType.PARAMETER_STRING,
          BOOL: ParameterType.PARAMETER_BOOL,
          INTEGER: ParameterType.PARAMETER_INTEGER}
#: ROS arguments that take a value, besides -p/--param, -r/--remap and --params-file.
_WITH_VALUE = ('-e', '--enclave', '--log-level', '--log-file-name', '--log-config-file')


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Describe a table entry to ROS: type, description with unit, range, read-only."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    desc = ParameterDescriptor(
        name=spec.name, type=_TYPES[spec.kind], description=spec.description + unit,
        additional_constraints=spec.range_text(), read_only=spec.read_only)
    if spec.kind == DOUBLE and spec.minimum is not None and spec.maximum is not None:
        # ROS ranges are closed; open ends are enforced by the table's check.
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
    if spec.kind == INTEGER and spec.minimum is not None and spec.maximum is not None:
        desc.integer_range = [IntegerRange(from_value=int(spec.minimum),
                                           to_value=int(spec.maximum), step=1)]
    return desc


@dataclass(frozen=True)
class StartupValues:
    """The start-up parameters a node's command line gives it: {name: value} by scope."""

    own: dict = field(default_factory=dict)
    """From the node's own sections and ``-p``; a later one wins."""
    shared: dict = field(default_factory=dict)
    """From wildcard (``/**``) sections."""


def startup_values(argv, name: str) -> StartupValues:
    """
    Return the start-up parameters that ``argv`` gives a node whose default name is ``name``.

    Reads every ``--ros-args`` block: ``--params-file F``, ``-p``/``--param key:=value``
    (the value typed as rcl types it) and the ``__node``/``__ns`` remaps that decide which
    sections the node reads (module docstring).

    Raises
    ------
    InvalidParameterError
        In one line, if a parameters file is missing, unreadable or malformed, or a ``-p``
        is not ``key:=value``.

    """
    params, files, remaps = [], [], []
    inside, i, argv = False, 0, list(argv or [])
    while i < len(argv):
        arg = argv[i]
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and arg in ('-p', '--param', '--params-file', '-r', '--remap', *_WITH_VALUE):
            if i + 1 >= len(argv):
                raise InvalidParameterError(f'{arg} needs a value')
            value = argv[i + 1]
            if arg == '--params-file':
                files.append(value)
            elif arg in ('-p', '--param'):
                params.append(value)
            elif arg in ('-r', '--remap'):
                remaps.append(value)
            i += 1
        i += 1
    node, namespace = name, '/'
    for rule in remaps:
        target, _, to = rule.rpartition(':=')
        scope, _, key = target.rpartition(':')
        if scope in ('', name):
            if key == '__node':
                node = to
            elif key == '__ns':
                namespace = '/' + to.strip('/')
    fqn = namespace.rstrip('/') + '/' + node
    own, shared = {}, {}
    for path in files:
        for section, values in read_sections(path).items():
            if applies(section, fqn):
                (shared if is_wildcard(section) else own).update(values)
    for rule in params:
        target, sep, text = rule.partition(':=')
        scope, _, key = target.rpartition(':')
        if not sep or not key:
            raise InvalidParameterError(f'-p {rule!r}: expected name:=value')
        if scope in ('', node, fqn):
            own[key] = parse_value(text, f'-p {rule!r}')
    return StartupValues(own, shared)


def declare_settings(node, settings_class, startup: StartupValues | None = None):
    """
    Declare every parameter of ``settings_class.table`` on ``node``; return its settings.

    ``startup`` (:func:`startup_values` of the node's command line) is checked first: a key
    of the node's own sections or ``-p`` that the table does not know is refused with the
    closest known name. An integer given for a double parameter is taken as that double.

    Raises
    ------
    InvalidParameterError
        Naming the first unknown key or invalid start-up value, in the table's words.

    """
    startup = startup or StartupValues()
    table = settings_class.table
    for key in startup.own:
        if key not in table and key not in ROS_PARAMETERS:
            raise unknown_parameter(settings_class.node, key)
    for key in startup.shared:
        warning = None if key in table else wildcard_typo(key)
        if warning:
            node.get_logger().warning(warning)
    given = {**startup.shared, **startup.own}
    values = {}
    for name, spec in table.items():
        default = _ros_value(spec, spec.default)
        try:
            param = node.declare_parameter(name, default, descriptor(spec))
        except ParameterException:
            # rclpy refused the start-up value for its type or range: say why in the table's
            # words; if the table accepts it (an integer for a double), declare it converted.
            if name not in given:
                raise
            param = node.declare_parameter(name, _ros_value(spec, spec.check(given[name])),
                                           descriptor(spec), ignore_override=True)
        values[name] = param.value
    return settings_class.from_parameters(values)


def _ros_value(spec: ParamSpec, value):
    """``value`` as rclpy declares a parameter of ``spec``'s type."""
    if spec.kind == DOUBLE_ARRAY:
        return [float(v) for v in value]
    if spec.kind == DOUBLE:
        return float(value)
    return value


def as_declared_types(table: dict[str, ParamSpec], params: list) -> list:
    """
    Pre-set callback: an integer, or a number written as text, sent for a double is that double.

    ``ros2 param set /fts_controller beta 1`` sends an integer, and ``... beta 1e6`` the
    string '1e6' (YAML 1.1 reads a float only with a dot, ``1.0e6``); the declared type is
    double, which rclpy would refuse with "Wrong parameter type". Text that is not a number
    is left as it is, and refused with the table's reason.
    """
    converted = []
    for param in params:
        spec = table.get(param.name)
        if spec is not None and spec.kind == DOUBLE and param.type_ == Parameter.Type.INTEGER:
            param = Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
        elif (spec is not None and spec.kind == DOUBLE
              and param.type_ == Parameter.Type.STRING and _number(param.value) is not None):
            param = Parameter(param.name, Parameter.Type.DOUBLE, _number(param.value))
        elif (spec is not None and spec.kind == DOUBLE_ARRAY
              and param.type_ == Parameter.Type.INTEGER_ARRAY):
            param = Parameter(param.name, Parameter.Type.DOUBLE_ARRAY,
                              [float(v) for v in param.value])
        converted.append(param)
    return converted


def _number(text: str) -> float | None:
    """Return the float that ``text`` spells ('1e6', ' 2.5 '), or None (also for nan and inf)."""
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def changed_settings(settings, params, build=None):
    """
    On-set validation: (SetParametersResult, (new settings, build(new)) or None).

    ``params`` are rclpy Parameters; ROS's own (``use_sim_time``) are left to rclpy.
    ``build(new)`` (e.g. ``law_from``) is called once, so a combination it refuses is refused
    with its reason, and what it built is kept for the post-set callback.
    """
    changes = {p.name: p.value for p in params if p.name not in ROS_PARAMETERS}
    try:
        new = settings.changed(changes)
        built = build(new) if build is not None else None
    except DftcError as error:
        return SetParametersResult(successful=False, reason=str(error)), None
    return SetParametersResult(successful=True), (new, built)
