"""Declare a node's parameters from the core's table and check every change against it."""

from __future__ import annotations

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException

from dftc_ros.core.errors import DftcError, InvalidParameterError
from dftc_ros.core.params import BOOL, DOUBLE, DOUBLE_ARRAY, INTEGER, STRING, ParamSpec

_TYPES = {DOUBLE: ParameterType.PARAMETER_DOUBLE,
          DOUBLE_ARRAY: ParameterType.PARAMETER_DOUBLE_ARRAY,
          STRING: ParameterType.PARAMETER_STRING,
          BOOL: ParameterType.PARAMETER_BOOL,
          INTEGER: ParameterType.PARAMETER_INTEGER}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """ParameterDescriptor of a table entry: description with unit, range, read-only flag."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    desc = ParameterDescriptor(
        name=spec.name, type=_TYPES[spec.kind], description=spec.description + unit,
        additional_constraints=spec.range_text(), read_only=spec.read_only,
        # Integers in a YAML for a double parameter (``t_final: 5``) are accepted and
        # converted by the table's check rather than refused for their type.
        dynamic_typing=spec.kind in (DOUBLE, DOUBLE_ARRAY))
    if spec.kind == DOUBLE and spec.minimum is not None and spec.maximum is not None:
        # ROS ranges are closed; open ends are enforced by the table's check.
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
    if spec.kind == INTEGER and spec.minimum is not None and spec.maximum is not None:
        desc.integer_range = [IntegerRange(from_value=int(spec.minimum),
                                           to_value=int(spec.maximum), step=1)]
    return desc


def declare_table(node, table: dict[str, ParamSpec]) -> dict:
    """Declare every parameter of ``table`` on ``node``; return the checked values.

    Raises
    ------
    DftcError
        Naming the first parameter whose start-up value (from a YAML or ``-p``) is invalid.
    """
    values = {}
    for name, spec in table.items():
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        try:
            param = node.declare_parameter(name, default, descriptor(spec))
        except ParameterException as error:
            # rclpy refused the start-up value (type or range): say it in the table's words.
            given = node._parameter_overrides.get(name)
            if given is not None:
                spec.check(given.value)
            raise InvalidParameterError(f"parameter '{name}': {error}") from None
        values[name] = spec.check(param.value)
    return values


def declare_node_parameters(node, table: dict[str, ParamSpec]) -> dict:
    """Refuse start-up values the table does not know, then :func:`declare_table`.

    Raises
    ------
    InvalidParameterError
        Naming the first unknown key (from a YAML or ``-p``) or invalid value.
    """
    unknown = undeclared_overrides(node, table)
    if unknown:
        raise InvalidParameterError(f'unknown parameter {unknown[0]!r} for {node.get_name()}')
    return declare_table(node, table)


def undeclared_overrides(node, table: dict[str, ParamSpec]) -> list[str]:
    """Names given to the node at start-up (YAML, ``-p``) that its table does not know."""
    known = set(table) | {'use_sim_time', 'start_type_description_service'}
    return sorted(name for name in node._parameter_overrides if name not in known)


def check_changes(table: dict[str, ParamSpec], current: dict, params, build) -> tuple:
    """Check a ``ros2 param set`` batch; return (SetParametersResult, new values or None).

    ``build(values)`` must raise a DftcError when the combination is invalid (for example a
    non-SPD P); its message becomes the refusal's reason.
    """
    values = dict(current)
    for param in params:
        if param.name == 'use_sim_time':
            continue
        spec = table.get(param.name)
        if spec is None:
            return SetParametersResult(successful=False,
                                       reason=f'unknown parameter {param.name!r}'), None
        if spec.read_only:
            return SetParametersResult(
                successful=False, reason=f"parameter '{param.name}' is read-only while "
                                         'running; restart the node to change it'), None
        try:
            values[param.name] = spec.check(param.value)
        except DftcError as error:
            return SetParametersResult(successful=False, reason=str(error)), None
    try:
        build(values)
    except DftcError as error:
        return SetParametersResult(successful=False, reason=str(error)), None
    return SetParametersResult(successful=True), values
