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
Every dependency of package.xml resolves as ``rosdep install --from-paths`` would resolve it.

Against the rosdistro snapshot in ``shared/rosdistro`` beside the repository (its README says
which commit): a key resolves when it is a top-level key of rosdep_base.yaml or
rosdep_python.yaml with an installer on **both** of Jazzy's Tier 1 platforms that this package
meets, Ubuntu noble and Debian bookworm (a ``pip`` entry counts), or a package released in
Jazzy's distribution.yaml.

A clone with no snapshot beside it (``mktemp -d``) checks against ``rosdistro_keys.yaml``, the
snapshot's rules for the keys checked here; where the snapshot is, a test holds the two equal.
``python test/test_rosdep_keys.py`` writes that file anew from the snapshot.
"""

from pathlib import Path
import re
import xml.etree.ElementTree as ElementTree

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
ROSDISTRO = ROOT.parent / 'shared' / 'rosdistro'
#: The snapshot's rules for the keys of package.xml and of the checker's own test.
EXTRACT = Path(__file__).with_name('rosdistro_keys.yaml')
#: The platforms a key must resolve on: (rosdep OS name, codename).
PLATFORMS = (('ubuntu', 'noble'), ('debian', 'bookworm'))
OSES = {os for os, _ in PLATFORMS}
#: libyaml's loader where PyYAML has it: the three files are 35 000 lines.
LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
#: Keys with the answer the checker must give (a ROS package, system and pip keys; invented
#: -pip keys resolve nowhere).
KNOWN = [('rclpy', []), ('python3-numpy', []), ('python3-rosbags-pip', []),
         ('mcap-ros2-support', []), ('python3-rotorpy-pip', ['anywhere']),
         ('python3-mcap-pip', ['anywhere'])]
TAGS = ('depend', 'build_depend', 'buildtool_depend', 'build_export_depend', 'exec_depend',
        'test_depend', 'doc_depend')


def snapshot() -> tuple[dict, set]:
    """Return the snapshot's rosdep rules by key and the names of the released packages."""
    rules = {}
    for name in ('rosdep_base.yaml', 'rosdep_python.yaml'):
        rules |= yaml.load((ROSDISTRO / name).read_text(), Loader=LOADER)
    released = set()
    distribution = yaml.load((ROSDISTRO / 'jazzy_distribution.yaml').read_text(), Loader=LOADER)
    for name, repository in distribution['repositories'].items():
        if 'release' in repository:
            released |= set(repository['release'].get('packages', [name]))
    return rules, released


def extract(rules: dict, released: set) -> dict:
    """Return the rules and releases of the keys checked here (``rosdistro_keys.yaml``)."""
    keys = sorted({key for _, key in dependencies()} | {key for key, _ in KNOWN})
    commit = re.search(r'commit ([0-9a-f]{40})', (ROSDISTRO / 'README.md').read_text())
    return {'snapshot': commit and commit.group(1),
            'rules': {key: {os: rule for os, rule in rules[key].items() if os in OSES}
                      for key in keys if isinstance(rules.get(key), dict)},
            'released': [key for key in keys if key in released]}


@pytest.fixture(scope='module')
def rosdistro():
    if ROSDISTRO.is_dir():
        return snapshot()
    data = yaml.safe_load(EXTRACT.read_text())
    return data['rules'], set(data['released'])


def installs(rule, codename: str) -> bool:
    """Whether one OS's rosdep rule installs something on ``codename``."""
    if isinstance(rule, dict) and not {'apt', 'pip', 'packages', 'source'} & rule.keys():
        rule = rule.get(codename, rule.get('*'))   # per-codename, null: not on that one
    return bool(rule)


def unresolved(key: str, rules: dict, released: set) -> list[str]:
    """List the platforms of PLATFORMS on which ``key`` does not resolve (none: it does)."""
    if key in released:
        return []
    rule = rules.get(key)
    if not isinstance(rule, dict):
        return ['anywhere']
    return [f'{os} {codename}' for os, codename in PLATFORMS
            if not installs(rule.get(os), codename)]


def dependencies():
    package = ElementTree.parse(ROOT / 'package.xml').getroot()
    return [(tag, element.text.strip()) for tag in TAGS for element in package.iter(tag)]


def test_package_xml_has_dependencies():
    assert {'exec_depend', 'test_depend'} <= {tag for tag, _ in dependencies()}


@pytest.mark.parametrize('tag, key', dependencies(), ids=lambda v: v)
def test_dependency_resolves_in_rosdep_or_jazzy(rosdistro, tag, key):
    missing = unresolved(key, *rosdistro)
    assert not missing, (f'<{tag}>{key}</{tag}> does not resolve on {", ".join(missing)} '
                         f'(no rosdep key, no released Jazzy package in {ROSDISTRO})')


@pytest.mark.parametrize('key, expected', KNOWN)
def test_the_rule_on_known_keys(rosdistro, key, expected):
    # the checker itself: ROS packages, system and pip keys resolve, invented -pip keys do not
    assert unresolved(key, *rosdistro) == expected


def test_a_codename_set_to_null_does_not_resolve():
    rules = {'k': {'ubuntu': {'*': ['k'], 'noble': None}, 'debian': {'pip': {'packages': ['k']}}}}
    assert unresolved('k', rules, set()) == ['ubuntu noble']


def test_the_extract_is_the_snapshots():
    if not ROSDISTRO.is_dir():
        pytest.skip(f'no rosdistro snapshot at {ROSDISTRO}: the keys were checked against '
                    f'{EXTRACT.name}')
    assert yaml.safe_load(EXTRACT.read_text()) == extract(*snapshot()), (
        f"{EXTRACT.name} is not the snapshot's: python test/test_rosdep_keys.py writes it")


if __name__ == '__main__':
    EXTRACT.write_text("# The rosdistro snapshot's rules for the keys test_rosdep_keys.py checks "
                       '(written by\n# python test/test_rosdep_keys.py from shared/rosdistro; '
                       'do not edit).\n'
                       + yaml.safe_dump(extract(*snapshot()), sort_keys=True))
    print(f'wrote {EXTRACT}')
