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
Read ROS 2 parameter YAML files (``/**/node_name: ros__parameters: ...``) without ROS.

The same files are passed to the nodes with ``--ros-args --params-file``; here they feed the
offline path and the orchestration script, so both see one set of values.
"""

from __future__ import annotations

from pathlib import Path
import sys

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.params import NODE_TABLES, PLANTS, wildcard_typo
from dftc_ros.core.settings import NODE_SETTINGS
from dftc_ros.core.simulate import Scenario
import yaml

#: Every node of the package that takes a parameters file (both plants).
NODES = tuple(NODE_TABLES)


def run_nodes(plant: str = 'lgvi_plant') -> tuple[str, ...]:
    """Return the three nodes of a run that flies ``plant`` (one of ``PLANTS``)."""
    if plant not in PLANTS:
        raise InvalidParameterError(f'plant must be one of {", ".join(PLANTS)}, got {plant!r}')
    return (plant, 'fts_controller', 'trajectory_publisher')


def warn_on_stderr(text: str) -> None:
    """How :func:`load_params` reports a warning by default: one line on stderr."""
    print(f'warning: {text}', file=sys.stderr, flush=True)


def load_params(path, warn=warn_on_stderr) -> dict:
    """
    Return {node: settings} for the three nodes, defaults filled in, all checked.

    A key of a wildcard section (``/**``) that no node of ours declares is ignored, as the
    nodes and ROS ignore it (``robot_name``, ``qos_overrides.*`` are for others); one that
    looks like a typo of ours (``core.params.wildcard_typo``) is passed to ``warn`` as
    ``<file>: wildcard section: no node ... did you mean 'gains'? ...``.

    Raises
    ------
    InvalidParameterError
        If the file is missing, not a parameters YAML, names an unknown node, has an unknown
        key in a node's own section, or holds a value outside its range.

    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise InvalidParameterError(f'parameters file {str(path)!r} does not exist') from None
    except OSError as error:
        raise InvalidParameterError(
            f'parameters file {str(path)!r} cannot be read: {error.strerror}') from None
    except UnicodeDecodeError as error:
        raise InvalidParameterError(
            f'parameters file {str(path)!r} is not UTF-8 text (byte {error.start})') from None
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise InvalidParameterError(f'{path}: not valid YAML: {_yaml_problem(error)}') from None
    if not isinstance(document, dict):
        raise InvalidParameterError(f'{path}: expected "node_name: ros__parameters: ..."')
    sections = {}
    for key, body in document.items():
        if not isinstance(key, str):
            raise InvalidParameterError(f'{path}: node name {key!r} is not a string')
        name = key.strip('/').split('/')[-1]
        if name not in NODE_TABLES and key.strip('/') not in ('**',):
            raise InvalidParameterError(
                f'{path}: unknown node {key!r}; expected one of {", ".join(NODES)}')
        if not isinstance(body, dict) or 'ros__parameters' not in body:
            raise InvalidParameterError(f'{path}: section {key!r} has no ros__parameters')
        values = body['ros__parameters'] or {}
        if not isinstance(values, dict):
            raise InvalidParameterError(
                f'{path}: ros__parameters of {key!r} must map names to values, got {values!r}')
        sections[name] = values
    shared = sections.pop('**', {})
    for key in shared:
        typo = wildcard_typo(key) if isinstance(key, str) else None
        if typo is not None and warn is not None:
            warn(f'{path}: {typo}')
    result = {}
    for node in NODES:
        given = {k: v for k, v in shared.items() if k in NODE_TABLES[node]}
        given.update(sections.get(node, {}))
        try:
            result[node] = NODE_SETTINGS[node].from_parameters(given)
        except InvalidParameterError as error:
            raise InvalidParameterError(f'{path}: {error}') from None
    return result


def _yaml_problem(error: yaml.YAMLError) -> str:
    """Put PyYAML's several-line message on one line: the problem and where it is."""
    problem = getattr(error, 'problem', None)
    mark = getattr(error, 'problem_mark', None)
    if problem and mark is not None:
        return f'{problem} at line {mark.line + 1}, column {mark.column + 1}'
    return ' '.join(str(error).split())


def scenario_of(params: dict) -> Scenario:
    """Return the :class:`Scenario` of {node: settings}, checked to fit together."""
    return Scenario(params['lgvi_plant'], params['fts_controller'],
                    params['trajectory_publisher'])


def with_overrides(params: dict, overrides: dict) -> dict:
    """Copy ``params`` with {name: value} set in every node that declares the name."""
    merged = dict(params)
    for name, value in overrides.items():
        if value is None:
            continue
        hit = False
        for node in NODES:
            if name in NODE_TABLES[node]:
                merged[node] = merged[node].changed({name: value}, running=False)
                hit = True
        if not hit:
            raise InvalidParameterError(f'no node has a parameter {name!r}')
    return merged


def write_params(params: dict, path, sim_time: dict | None = None) -> None:
    """
    Write {node: settings} as a ROS 2 parameters YAML that ``--params-file`` accepts.

    ``use_sim_time`` is true for every node unless ``sim_time`` says otherwise by node name.
    """
    sim_time = sim_time or {}
    # '/**/name' matches the node in any namespace (``-r __ns:=/uav1``), as a plain
    # 'name' key would not.
    document = {f'/**/{node}': {'ros__parameters': {'use_sim_time': sim_time.get(node, True)}
                                | {k: _plain(v) for k, v in settings.as_parameters().items()}}
                for node, settings in params.items()}
    Path(path).write_text(yaml.safe_dump(document, sort_keys=False))


def _plain(value):
    return list(value) if isinstance(value, tuple) else value
