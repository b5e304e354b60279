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
Typed settings of the three nodes: one frozen dataclass per node, made from its table.

Each class has one field per entry of its table in ``dftc_ros.core.params`` (same name,
default and rule), and checks every field, and the rules that tie fields together, once,
when an instance is made. A node holds one instance; a parameter change makes a new one
with :meth:`changed`, so the settings in use are always a whole, checked set.

Examples
--------
>>> from dftc_ros.core.settings import ControllerSettings
>>> ControllerSettings(beta=0.02).beta
0.02
>>> ControllerSettings().changed({'p': 2.5})
Traceback (most recent call last):
...
dftc_ros.core.errors.InvalidParameterError: parameter 'p' = 2.5 is outside (1, 2)

"""

from __future__ import annotations

import dataclasses
import math

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.model import gain_matrix
from dftc_ros.core.params import (
    CONTROLLER,
    ParamSpec,
    PLANT,
    ROS_PARAMETERS,
    ROTORPY_PLANT,
    TRAJECTORY,
    unknown_parameter,
)


def _settings_class(name: str, node: str, table: dict[str, ParamSpec], doc: str,
                    cross_check=None):
    """Make a frozen dataclass with one checked field per table entry."""
    def __post_init__(self):  # noqa: N807 - the dataclass hook
        for spec in table.values():
            object.__setattr__(self, spec.name, spec.check(getattr(self, spec.name)))
        if cross_check is not None:
            cross_check(self)

    def changed(self, changes: dict, running: bool = True):
        """
        Return a copy with ``changes`` ({name: value}) applied and checked as a whole.

        Raises
        ------
        InvalidParameterError
            For an unknown name, a read-only one while ``running``, a value that breaks its
            rule, or a combination that does (a non-SPD P, a tilt limit without gravity).

        """
        for key in changes:
            if key not in table:
                raise unknown_parameter(node, key)
            if running and table[key].read_only:
                raise InvalidParameterError(f"parameter '{key}' is read-only while running; "
                                            'restart the node to change it')
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_parameters(cls, values: dict):
        """
        Make settings from a ``ros__parameters`` mapping: unknown keys refused, defaults filled.

        ROS's own parameters (``use_sim_time``, ...) are ignored.
        """
        for key in values:
            if key not in table and key not in ROS_PARAMETERS:
                raise unknown_parameter(node, key)
        return cls(**{k: v for k, v in values.items() if k in table})

    def as_parameters(self) -> dict:
        """{name: value}, as a ``ros__parameters`` section would hold them."""
        return {spec.name: getattr(self, spec.name) for spec in table.values()}

    fields = [(spec.name, object, dataclasses.field(default=spec.default))
              for spec in table.values()]
    cls = dataclasses.make_dataclass(
        name, fields, frozen=True, namespace={
            '__post_init__': __post_init__, 'changed': changed,
            'from_parameters': from_parameters, 'as_parameters': as_parameters,
            '__doc__': doc, 'node': node, 'table': table})
    cls.__module__ = __name__
    return cls


def _check_controller(settings) -> None:
    gain_matrix('P', settings.P)
    gain_matrix('P_r', settings.P_r)
    if settings.max_tilt and not any(settings.gravity):
        raise InvalidParameterError('max_tilt needs a nonzero gravity: the tilt is measured '
                                    'from the direction opposite to it (set max_tilt: 0.0)')
    weight = settings.mass * math.sqrt(sum(g * g for g in settings.gravity))
    most = (settings.max_thrust / weight if settings.max_thrust and weight
            else settings.thrust_to_weight)           # the largest thrust / m‖g‖; 0: none
    if most and settings.min_thrust > most:
        raise InvalidParameterError(
            f"parameter 'min_thrust' = {settings.min_thrust:g} of the weight is above the "
            f'largest thrust, {most:g} of it (max_thrust, thrust_to_weight)')
    if not settings.world_frame:
        raise InvalidParameterError("parameter 'world_frame' must not be empty")


def _check_frames(settings) -> None:
    for name in ('world_frame', 'body_frame'):
        if hasattr(settings, name) and not getattr(settings, name):
            raise InvalidParameterError(f"parameter '{name}' must not be empty")


PlantSettings = _settings_class(
    'PlantSettings', 'lgvi_plant', PLANT,
    'Settings of ``lgvi_plant``: the fields of ``params.PLANT``, checked (units there).',
    _check_frames)
ControllerSettings = _settings_class(
    'ControllerSettings', 'fts_controller', CONTROLLER,
    'Settings of ``fts_controller``: the fields of ``params.CONTROLLER``, checked; P and P_r '
    'symmetric positive definite.', _check_controller)
TrajectorySettings = _settings_class(
    'TrajectorySettings', 'trajectory_publisher', TRAJECTORY,
    'Settings of ``trajectory_publisher``: the fields of ``params.TRAJECTORY``, checked.',
    _check_frames)


def _check_rotorpy_frames(settings) -> None:
    _check_frames(settings)
    if settings.body_frame == settings.world_frame:
        raise InvalidParameterError(
            f"parameter 'body_frame' = {settings.body_frame!r} is the world frame: rotorpy_plant "
            'publishes the twist in the body frame (REP-105), and a reader would take it as a '
            'world-frame twist')


RotorpyPlantSettings = _settings_class(
    'RotorpyPlantSettings', 'rotorpy_plant', ROTORPY_PLANT,
    'Settings of ``rotorpy_plant``: the fields of ``params.ROTORPY_PLANT``, checked.',
    _check_rotorpy_frames)

#: The settings class of each node, by executable name.
NODE_SETTINGS = {cls.node: cls for cls in (PlantSettings, ControllerSettings,
                                           TrajectorySettings, RotorpyPlantSettings)}


def steps_for(t_final: float, dt: float) -> int:
    """N = round(t_final/Δt): the number of steps of a run of ``t_final`` s."""
    return int(round(t_final / dt))
