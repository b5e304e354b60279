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
Without rotorpy (and the test-only packages) the package imports and its core programs run.

A ``sitecustomize.py`` on PYTHONPATH puts first on ``sys.meta_path`` a finder that makes the
import of the hidden packages fail as an uninstalled package does (``ModuleNotFoundError``),
in every process the test starts: a venv without them, at the cost of a few imports.
"""

from importlib import metadata
import os
from pathlib import Path
import pkgutil
import shutil
import subprocess
import sys

import dftc_ros
from dftc_ros.sim.extras import EXTRAS
import pytest

#: What a user of the core programs may not have: the extras, and what only tests import.
HIDDEN = ('rotorpy', 'distributed', 'dask', 'mcap', 'mcap_ros2', 'hypothesis', 'pytest')
#: The modules that need rotorpy; they say so in one line.
ROTORPY_MODULES = ('dftc_ros.sim.quadrotor', 'dftc_ros.sim.rotorpy_vehicle',
                   'dftc_ros.sim.compare')
NO_ROTORPY = f'rotorpy is not installed: pip install {EXTRAS["rotorpy"]}'
FINDER = '''
import os, sys

class Hide:
    """Fail the import of the packages in DFTC_HIDE as if they were not installed."""

    hidden = set(os.environ['DFTC_HIDE'].split(','))

    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in self.hidden:
            raise ModuleNotFoundError(f'No module named {name!r}', name=name)

sys.meta_path.insert(0, Hide())
'''


@pytest.fixture(scope='module')
def env(tmp_path_factory):
    folder = tmp_path_factory.mktemp('hide')
    (folder / 'sitecustomize.py').write_text(FINDER)
    path = os.pathsep.join([str(folder)] + [p for p in [os.environ.get('PYTHONPATH')] if p])
    return dict(os.environ, PYTHONPATH=path, DFTC_HIDE=','.join(HIDDEN))


def run(env, *command, cwd=None):
    return subprocess.run(command, env=env, capture_output=True, text=True, timeout=120,
                          cwd=cwd)


def executable(name):
    found = shutil.which(name)
    assert found, f'{name} is not on PATH (bash .ci/dev puts it there)'
    return found


def test_the_hidden_packages_are_hidden(env):
    done = run(env, sys.executable, '-c', 'import rotorpy')
    assert done.returncode == 1 and "ModuleNotFoundError: No module named 'rotorpy'" in \
        done.stderr, done.stderr


def test_every_module_but_the_rotorpy_ones_imports(env):
    modules = sorted(m.name for m in pkgutil.walk_packages(dftc_ros.__path__, 'dftc_ros.'))
    assert set(ROTORPY_MODULES) < set(modules) and 'dftc_ros.nodes.rotorpy_plant' in modules
    code = f"""
import importlib, sys
from dftc_ros.sim.extras import MissingExtraError
for name in {modules!r}:
    try:
        importlib.import_module(name)
    except MissingExtraError as error:
        assert name in {ROTORPY_MODULES!r}, (name, error)
        assert str(error) == {NO_ROTORPY!r}, error
    else:
        assert name not in {ROTORPY_MODULES!r}, name
hidden = sorted(m for m in sys.modules if m.split('.')[0] in {HIDDEN!r})
assert not hidden, hidden
"""
    done = run(env, sys.executable, '-c', code)
    assert done.returncode == 0, done.stderr


def test_dftc_sim_offline_runs_a_paper_case(env, tmp_path):
    done = run(env, executable('dftc_sim'), '--offline', '--params-file', 'paper_dt0p1.yaml',
               '--t-final', '1', '--out', str(tmp_path / 'out'), '--quiet')
    assert done.returncode == 0, done.stderr
    assert (tmp_path / 'out' / 'summary.json').exists()
    assert (tmp_path / 'out' / 'errors_thrust.png').exists()


@pytest.mark.parametrize('command, line', [
    (('rotorpy_plant',), f'rotorpy_plant: {NO_ROTORPY}'),
    (('rotorpy_plant', '--ros-args', '-p', 'mode:=lockstep'), f'rotorpy_plant: {NO_ROTORPY}'),
    (('dftc_sim', '--plant', 'rotorpy', '--out', 'x'), f'dftc_sim: error: {NO_ROTORPY}'),
    (('dftc_sim', '--plant', 'rotorpy', '--offline', '--out', 'x'),
     f'dftc_sim: error: {NO_ROTORPY}'),
    (('dftc_sim', '--compare', '--quick', '--out', 'x'), f'dftc_sim: error: {NO_ROTORPY}'),
    (('dftc_bringup', '--plant', 'rotorpy'), f'dftc_bringup: error: {NO_ROTORPY}'),
], ids=' '.join)
def test_a_rotorpy_program_says_in_one_line_how_to_get_it(env, tmp_path, command, line):
    done = run(env, executable(command[0]), *command[1:], cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [line], done.stderr
    assert not any(tmp_path.iterdir()), 'it wrote something before it failed'


def test_a_campaign_on_rotorpy_says_it_too(env, tmp_path):
    spec = tmp_path / 'spec.yaml'
    spec.write_text('plant: rotorpy\nparams_file: rotorpy_helix.yaml\nt_final: 0.5\n'
                    'grid: {fts_controller.dt: [0.01]}\ncases: {one: {}}\n')
    done = run(env, executable('dftc_campaign'), str(spec), '--out', str(tmp_path / 'out'),
               '--workers', '1')
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [f'dftc_campaign: error: {NO_ROTORPY}'], done.stderr
    assert not (tmp_path / 'out').exists()


def test_the_extras_are_setup_py_s_and_the_ci_pins():
    pins = (Path(__file__).resolve().parents[1] / '.ci' / 'requirements.txt').read_text()
    extras = [r.split(';')[0].replace(' ', '') for r in metadata.requires('dftc_ros')
              if 'extra ==' in r]
    assert sorted(extras) == sorted(EXTRAS.values()), 'reinstall: bash .ci/dev env'
    assert set(EXTRAS.values()) <= set(pins.splitlines())
