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

"""Packaging: one version everywhere, a rosdep key for every import, package.xml format 3."""

import ast
from importlib import metadata
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ElementTree

import dftc_ros
from dftc_ros.sim.extras import EXTRAS

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ElementTree.parse(ROOT / 'package.xml').getroot()

#: Top-level Python module -> its rosdep key (ROS packages are their own key).
ROSDEP = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
          'rosbags': 'python3-rosbags-pip', 'mcap_ros2': 'mcap-ros2-support',
          'pytest': 'python3-pytest', 'hypothesis': 'python3-hypothesis',
          'scipy': 'python3-scipy'}
#: Modules with no rosdep key, from pip: the extras (dftc_ros/sim/extras.py, README "Optional
#: parts"), and Foxglove's reader, which mcap-ros2-support's pip package brings.
PIP_ONLY = set(EXTRAS) | {'mcap'}


def keys(tag: str) -> set[str]:
    return {element.text.strip() for element in PACKAGE.iter(tag)}


def imported(folder: str) -> set[str]:
    """Top-level modules that the .py files under ``folder`` import, stdlib and ours left out."""
    found = set()
    for path in (ROOT / folder).rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split('.')[0])
    local = {p.stem for p in (ROOT / folder).glob('*.py')}   # test helpers, conftest
    return {m for m in found if m not in sys.stdlib_module_names and m != 'dftc_ros'
            and m not in local and m not in PIP_ONLY}


def test_one_version_in_package_xml_setup_changelog_and_the_module():
    version = PACKAGE.find('version').text
    assert dftc_ros.__version__ == version, 'reinstall: bash .ci/dev env'
    changelog = (ROOT / 'CHANGELOG.rst').read_text()
    top = re.search(r'^(\d+\.\d+\.\d+) \(\d{4}-\d\d-\d\d\)$', changelog, re.M)
    assert top and top.group(1) == version, 'the newest CHANGELOG.rst entry is not package.xml'


def test_every_import_of_the_package_has_its_exec_depend():
    wanted = {ROSDEP.get(m, m) for m in imported('dftc_ros')}
    declared = keys('exec_depend') | keys('depend')
    assert wanted - declared == set(), 'imported but not declared'
    assert declared - wanted == set(), 'declared but not imported'


def test_every_import_of_the_tests_has_a_dependency():
    declared = keys('exec_depend') | keys('depend') | keys('test_depend')
    wanted = {ROSDEP.get(m, m) for m in imported('test')}
    assert wanted - declared == set(), 'imported by the tests but not declared'


def test_every_test_depend_is_imported_by_the_tests():
    # ament_flake8 and ament_pep257 (test_flake8.py, test_pep257.py) are their own keys
    wanted = {ROSDEP.get(m, m) for m in imported('test')}
    assert keys('test_depend') - wanted == set(), 'a test_depend that no test imports'


def test_the_license_file_is_the_declared_license():
    assert PACKAGE.find('license').text == 'Apache-2.0'
    assert 'Apache License' in (ROOT / 'LICENSE').read_text()[:200]


def test_package_xml_is_format_3_as_ros2_pkg_and_bloom_read_it():
    # REP 149: format 3, the name and version of setup.py, a maintainer with an e-mail, a
    # license, ament_python as the build type; <url> types among website/repository/bugtracker
    assert PACKAGE.tag == 'package' and PACKAGE.get('format') == '3'
    installed = metadata.metadata('dftc_ros')
    setup = re.search(r"^package_name = '(\w+)'$", (ROOT / 'setup.py').read_text(), re.M)
    assert PACKAGE.find('name').text == setup.group(1) == 'dftc_ros'
    assert re.fullmatch(r'\d+\.\d+\.\d+', PACKAGE.find('version').text)
    assert PACKAGE.find('version').text == installed['Version'], 'reinstall: bash .ci/dev env'
    assert PACKAGE.find('description').text.strip()
    maintainers = PACKAGE.findall('maintainer')
    assert maintainers and all(re.fullmatch(r'[^@\s]+@[^@\s]+\.\w+', m.get('email', ''))
                               and m.text.strip() for m in maintainers)
    assert installed['Maintainer-email'] == maintainers[0].get('email')
    assert [e.text for e in PACKAGE.findall('export/build_type')] == ['ament_python']
    assert {u.get('type', 'website') for u in PACKAGE.findall('url')} <= {
        'website', 'repository', 'bugtracker'}
    assert all(element.text and element.text.strip() == element.text
               for element in PACKAGE.iter() if element.tag.endswith('depend'))


def test_the_placeholders_a_releaser_fills_in_are_listed_in_the_readme():
    releasing = (ROOT / 'README.md').read_text().split('## Releasing\n')[1].split('\n## ')[0]
    maintainer = PACKAGE.find('maintainer')
    if maintainer.get('email').endswith('example.com'):
        assert maintainer.get('email') in releasing
    if not PACKAGE.findall('url'):
        assert '<url type="repository">' in releasing and '<url type="bugtracker">' in releasing
