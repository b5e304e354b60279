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
Read ROS 2 parameter files with rcl's rules, and write them; no ROS needed.

The same files are passed to the nodes with ``--ros-args --params-file``, where rcl's
``rcl_yaml_param_parser`` reads them; :func:`read_sections` reads them as it does, for the
offline path, ``dftc_bringup`` and the nodes' own start-up checks (``ros.parameters``), so
every reader sees one set of values and refuses the same files:

- node names are the keys down to ``ros__parameters`` joined by ``/`` (``uav1:
  fts_controller:`` is ``uav1/fts_controller``), each a valid ROS name or ``*``/``**``;
- a plain scalar is a bool (``true``, ``yes``, ``on``, ... in rcl's spellings), else an
  integer if C's ``strtol(text, 0)`` reads all of it (``010`` is 8, ``0x10`` 16), else a
  double if ``strtod`` does (``1e3``, ``.inf``, ``nan``; out of range: text), else text;
  quoted or ``!!str`` scalars are text; other tags are ignored;
- a list holds one type (``[0, 0, 9.81]`` is refused: write ``0.0``), no lists or maps;
- no aliases, no empty plain values; a later value, and a later section, wins.

:func:`applies` is rcl's match of a section name against a node's fully qualified name:
``*`` stands for one name token, ``/**`` for any number of them.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
import re
import sys

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.params import NODE_TABLES, PLANTS, wildcard_typo
from dftc_ros.core.settings import NODE_SETTINGS
from dftc_ros.core.simulate import Scenario
import yaml

#: Every node of the package that takes a parameters file (both plants).
NODES = tuple(NODE_TABLES)
PARAMS_KEY = 'ros__parameters'
WILDCARDS = ('*', '**')
_TRUE = {'Y', 'y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON'}
_FALSE = {'N', 'n', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF'}
_SPECIAL = {f'{sign}.{word}': float(f'{sign or "+"}{word.lower()}')
            for sign in ('', '+', '-') for word in ('inf', 'Inf', 'INF')}
_SPECIAL.update({f'.{word}': float('nan') for word in ('nan', 'NaN', 'NAN')})
_TOKEN = r'(\*\*?|[A-Za-z_][A-Za-z0-9_]*)'   # a name token of a section, or a wildcard
_NAME = re.compile(rf'/?({_TOKEN}/)*{_TOKEN}')
_LIBC = ctypes.CDLL(None, use_errno=True)
_LIBC.strtol.restype, _LIBC.strtod.restype = ctypes.c_long, ctypes.c_double
_LIBC.strtol.argtypes = (ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p), ctypes.c_int)
_LIBC.strtod.argtypes = (ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p))


def run_nodes(plant: str = 'lgvi_plant') -> tuple[str, ...]:
    """Return the three nodes of a run that flies ``plant`` (one of ``PLANTS``)."""
    if plant not in PLANTS:
        raise InvalidParameterError(f'plant must be one of {", ".join(PLANTS)}, got {plant!r}')
    return (plant, 'fts_controller', 'trajectory_publisher')


def warn_on_stderr(text: str) -> None:
    """How :func:`load_params` reports a warning by default: one line on stderr."""
    print(f'warning: {text}', file=sys.stderr, flush=True)


class _Composer(yaml.SafeLoader):
    """PyYAML's node graph with no typing of its own (rcl types the text) and no aliases."""

    def resolve(self, kind, value, implicit):
        return ''     # an untagged node; an explicit tag (``!!str``) is kept

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            raise InvalidParameterError(f'line {self.peek_event().start_mark.line + 1}: '
                                        'aliases (*name) are not supported by rcl')
        return super().compose_node(parent, index)


def _line(node) -> str:
    return f'line {node.start_mark.line + 1}'


def _c_number(function, text: str, *base):
    """Return what C's strtol/strtod reads from all of ``text``, or None (as rcl tests it)."""
    rest = ctypes.c_char_p()
    ctypes.set_errno(0)
    value = function(text.encode(), ctypes.byref(rest), *base)
    return value if ctypes.get_errno() == 0 and rest.value == b'' else None


def scalar_value(node):
    """Return a YAML scalar node as rcl types it: bool, int, float or str (module docstring)."""
    text = node.value
    if node.style not in ("'", '"') and text == '':
        raise InvalidParameterError(f'{_line(node)}: no value')
    if node.style in ("'", '"') or node.tag == 'tag:yaml.org,2002:str':
        return text
    if text in _TRUE or text in _FALSE:
        return text in _TRUE
    integer = _c_number(_LIBC.strtol, text, 0)
    if integer is not None:
        return integer
    number = _SPECIAL.get(text, _c_number(_LIBC.strtod, text))
    return text if number is None else number


def value_of(node):
    """Return a parameter value node as rcl reads it: a scalar, or a list of one type."""
    if isinstance(node, yaml.MappingNode):
        raise InvalidParameterError(f'{_line(node)}: a map is not a parameter value')
    if isinstance(node, yaml.ScalarNode):
        return scalar_value(node)
    if any(not isinstance(item, yaml.ScalarNode) for item in node.value):
        raise InvalidParameterError(f'{_line(node)}: a list holds numbers, bools or text, not '
                                    'lists or maps')
    values = [scalar_value(item) for item in node.value]
    kinds = sorted({type(v).__name__ for v in values})
    if len(kinds) > 1:
        raise InvalidParameterError(
            f'{_line(node)}: {values} mixes types ({", ".join(kinds)}); rcl needs one type '
            'per list (write 0.0, not 0)')
    return values


def parse_value(text: str, where: str):
    """Return a ``-p name:=value`` value as rcl reads it (a YAML scalar or list)."""
    try:
        node = yaml.compose(text, Loader=_Composer)
        return '' if node is None else value_of(node)
    except (yaml.YAMLError, InvalidParameterError) as error:
        raise InvalidParameterError(f'{where}: not a parameter value: {_problem(error)}') from None


def read_sections(path) -> dict[str, dict]:
    """
    Return {section name: {parameter: value}} of a ``--params-file``, as rcl reads it.

    Sections keep their names as written (``fts_controller``, ``/**``, ``uav1/lgvi_plant``),
    in the order rcl keeps them (a name met again adds to its first place); nested maps of
    parameters are dotted names (``qos_overrides./odom.depth``).

    Raises
    ------
    InvalidParameterError
        In one line naming the file, for a file that is missing, unreadable or not UTF-8, not
        YAML, or that rcl refuses (the rules of the module docstring).

    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise InvalidParameterError(f'parameters file {str(path)!r} cannot be read: '
                                    f'{path.name!r} does not exist') from None
    except OSError as error:
        raise InvalidParameterError(
            f'parameters file {str(path)!r} cannot be read: {error.strerror}') from None
    except UnicodeDecodeError as error:
        raise InvalidParameterError(
            f'parameters file {str(path)!r} is not UTF-8 text (byte {error.start})') from None
    sections = {}
    try:
        for document in yaml.compose_all(text, Loader=_Composer):
            if isinstance(document, yaml.SequenceNode):
                raise InvalidParameterError(
                    f'{_line(document)}: expected "node_name: ros__parameters: ...", got a list')
            if isinstance(document, yaml.MappingNode):
                _read_names(document, [], sections)
    except yaml.YAMLError as error:
        raise InvalidParameterError(f'{path} is not valid YAML: {_problem(error)}') from None
    except InvalidParameterError as error:
        raise InvalidParameterError(f'{path}: {error}') from None
    return sections


def _read_names(mapping, names: list, sections: dict) -> None:
    """Read the node names of a map, down to their ``ros__parameters``."""
    done = False
    for key, body in mapping.value:
        if not isinstance(key, yaml.ScalarNode) or key.value == '':
            raise InvalidParameterError(f'{_line(key)}: a node name must be a non-empty text')
        if done:      # rcl: "Internal error creating param namespace"
            raise InvalidParameterError(f'{_line(key)}: {key.value!r} follows {PARAMS_KEY} in '
                                        f'the section {"/".join(names)!r}')
        if not key.value.startswith(PARAMS_KEY):
            if not isinstance(body, yaml.MappingNode):
                raise InvalidParameterError(
                    f'{_line(body)}: section {"/".join(names or [key.value])!r} has no '
                    f'{PARAMS_KEY} before its value {key.value!r}')
            _read_names(body, names + [key.value], sections)
            continue
        if not names:
            raise InvalidParameterError(f'{_line(key)}: no node name before {PARAMS_KEY}')
        name = names[0]
        for inner in names[1:]:             # rcl's join: 'uav1', 'fts' and '/', 'fts'
            name += inner if name.endswith('/') else '/' + inner
        _check_name(name)
        if isinstance(body, yaml.SequenceNode) and not body.value:
            body = yaml.MappingNode('', [])  # ros__parameters: [] is an empty section
        if not isinstance(body, yaml.MappingNode):
            got = body.value if isinstance(body, yaml.ScalarNode) else value_of(body)
            raise InvalidParameterError(f'{_line(body)}: {PARAMS_KEY} of {name!r} must map '
                                        f'names to values, got {got!r}')
        _read_parameters(body, '', sections.setdefault(name, {}))
        done = True


def _check_name(name: str) -> None:
    """Refuse a section name that rcl refuses: tokens are ROS names, ``*`` or ``**``."""
    if not _NAME.fullmatch(name):
        raise InvalidParameterError(
            f'node name {name} is not a string of ROS name tokens (letters, digits and _, '
            "not starting with a digit) or '*', '**'")


def _read_parameters(mapping, prefix: str, values: dict) -> None:
    for key, body in mapping.value:
        if not isinstance(key, yaml.ScalarNode) or key.value == '':
            raise InvalidParameterError(f'{_line(key)}: a parameter name must be a non-empty text')
        if isinstance(body, yaml.MappingNode):
            _read_parameters(body, f'{prefix}{key.value}.', values)
        else:
            try:
                values[prefix + key.value] = value_of(body)
            except InvalidParameterError as error:       # name the parameter
                line, _, problem = str(error).partition(': ')
                problem = 'has no value' if problem == 'no value' else problem
                raise InvalidParameterError(f'{line}: {prefix}{key.value} {problem}') from None


def applies(section: str, fqn: str) -> bool:
    """Return True if the section ``section`` is read by the node ``fqn`` (``/uav1/name``)."""
    name = section if section.startswith('/') else '/' + section
    pattern = re.escape(name).replace(r'/\*\*', '(/[^/]+)*').replace(r'/\*', '/[^/]+')
    return re.fullmatch(pattern, fqn) is not None


def is_wildcard(section: str) -> bool:
    """Return True if the section names no node (``/**``, ``/uav1/*``): a shared one."""
    return section.rsplit('/', 1)[-1] in WILDCARDS


def load_params(path, warn=warn_on_stderr, namespace: str = '/') -> dict:
    """
    Return {node: settings} for every node in ``namespace``, defaults filled in, all checked.

    Each node gets the values of the sections that rcl gives it (:func:`applies`), a later
    one winning. A key of a shared section (``/**``) that the node does not declare is
    ignored, as the nodes and ROS ignore it (``robot_name``, ``qos_overrides.*`` are for
    others); one that looks like a typo of ours (``core.params.wildcard_typo``) is passed to
    ``warn`` as ``<file>: wildcard section: no node ... did you mean 'gains'? ...``.

    Raises
    ------
    InvalidParameterError
        If the file is missing or refused by rcl (:func:`read_sections`), holds no section,
        names a node that is not ours (a typo rcl would pass by), has an unknown key in a
        node's own section, or holds a value outside its range.

    """
    path = Path(path)
    sections = read_sections(path)
    if not sections:
        raise InvalidParameterError(f'{path}: expected "node_name: ros__parameters: ..."')
    for name, values in sections.items():
        if not is_wildcard(name) and name.rsplit('/', 1)[-1] not in NODE_TABLES:
            raise InvalidParameterError(
                f'{path}: unknown node {name!r}; expected one of {", ".join(NODES)}')
        for key in values if is_wildcard(name) and warn is not None else ():
            typo = wildcard_typo(key)
            if typo is not None:
                warn(f'{path}: {typo}')
    result = {}
    for node in NODES:
        fqn = namespace.rstrip('/') + '/' + node
        given = {}
        for name, values in sections.items():
            if applies(name, fqn):
                given.update(values if not is_wildcard(name) else
                             {k: v for k, v in values.items() if k in NODE_TABLES[node]})
        try:
            result[node] = NODE_SETTINGS[node].from_parameters(given)
        except InvalidParameterError as error:
            raise InvalidParameterError(f'{path}: {error}') from None
    return result


def _problem(error) -> str:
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
    Path(path).write_text(yaml.dump(document, Dumper=_Dumper, sort_keys=False))


def _plain(value):
    return list(value) if isinstance(value, tuple) else value


class _Dumper(yaml.SafeDumper):
    """PyYAML's safe dump, text quoted where rcl would read a number or a bool (1e3, 010)."""

    def represent_str(self, text):
        plain = text and isinstance(scalar_value(yaml.ScalarNode('', text)), str)
        return self.represent_scalar('tag:yaml.org,2002:str', text, style=None if plain else "'")


_Dumper.add_representer(str, _Dumper.represent_str)
