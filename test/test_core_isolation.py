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
dftc_ros.core imports only the standard library and numpy: never rclpy (README, "Layout and docs").

Each module is imported in a fresh interpreter, so a module that pulls in rclpy cannot hide
behind one imported earlier in the pytest process.
"""

import importlib.util
import json
import pkgutil
import subprocess
import sys

import pytest

CORE = importlib.util.find_spec('dftc_ros.core')
MODULES = sorted(info.name for info in pkgutil.iter_modules(CORE.submodule_search_locations))

PROBE = r"""
import importlib, json, sys
before = set(sys.modules)
importlib.import_module(sys.argv[1])
added = sorted({name.split('.')[0] for name in set(sys.modules) - before})
print(json.dumps({'rclpy': sorted(n for n in sys.modules if n.split('.')[0] == 'rclpy'),
                  'third_party': [n for n in added
                                  if n not in sys.stdlib_module_names
                                  and n not in ('numpy', 'dftc_ros')]}))
"""


def probe(module: str) -> dict:
    done = subprocess.run([sys.executable, '-c', PROBE, module], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, f'importing {module} failed:\n{done.stderr}'
    return json.loads(done.stdout)


def test_every_core_module_is_probed():
    # The list is read from the package folder, not typed in: a new module is probed too.
    for expected in ('laws', 'model', 'monitor', 'params', 'plant', 'settings', 'simulate',
                     'timing', 'trajectory'):
        assert expected in MODULES


@pytest.mark.parametrize('module', ['dftc_ros.core'] + [f'dftc_ros.core.{m}' for m in MODULES])
def test_core_module_imports_no_rclpy(module):
    found = probe(module)
    assert found['rclpy'] == [], f'{module} imported {found["rclpy"]}'
    assert found['third_party'] == [], f'{module} imported {found["third_party"]}'


def test_probe_would_see_rclpy():
    # The probe itself can fail: importing rclpy (installed with the ROS wheels) is reported.
    found = probe('rclpy')
    assert 'rclpy' in found['rclpy']
    assert 'rclpy' in found['third_party']
