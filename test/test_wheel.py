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
A pip install from a wheel: the executables on PATH (``<prefix>/bin``), none for ``ros2 run``.

A wheel ignores setup.cfg's ``install_scripts`` (colcon honours it: test_ros_colcon.py), so
``<prefix>/lib/dftc_ros/``, where ``ros2 run`` and ``ros2 pkg executables`` look, stays
empty; the README's "Install" says so. The wheel is built from a copy of the sources (a build
in the tree would leave build/ and *.egg-info there) and installed with ``--prefix``.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys
import zipfile

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What setup.py reads: the package, its data files and the metadata.
SOURCES = ('dftc_ros', 'resource', 'config', 'setup.py', 'setup.cfg', 'package.xml', 'LICENSE',
           'CHANGELOG.rst')
SCRIPTS = ('trajectory_publisher', 'fts_controller', 'lgvi_plant', 'rotorpy_plant', 'dftc_sim',
           'dftc_monte_carlo', 'dftc_bringup', 'dftc_campaign')


def pip(*args, cwd):
    done = subprocess.run([sys.executable, '-m', 'pip', '--disable-pip-version-check', *args],
                          cwd=cwd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr


@pytest.fixture(scope='module')
def prefix(tmp_path_factory):
    root = tmp_path_factory.mktemp('wheel')
    source = root / 'source'
    for name in SOURCES:
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy2
        copy(ROOT / name, source / name, **({'ignore': shutil.ignore_patterns('__pycache__')}
                                            if (ROOT / name).is_dir() else {}))
    pip('wheel', '--no-deps', '--no-build-isolation', '--wheel-dir', str(root / 'dist'),
        str(source), cwd=root)
    wheel, = (root / 'dist').glob('dftc_ros-*.whl')
    # --ignore-installed: with --prefix alone pip uninstalls the dftc_ros of this environment
    # (the editable install of bash .ci/dev) before it installs into the prefix
    pip('install', '--no-deps', '--no-index', '--ignore-installed', '--prefix',
        str(root / 'prefix'), str(wheel), cwd=root)
    return root / 'prefix', wheel


def test_the_wheel_holds_the_package_configs_and_entry_points(prefix):
    names = zipfile.ZipFile(prefix[1]).namelist()
    assert 'dftc_ros/sim/cli.py' in names
    assert any(n.endswith('.data/data/share/dftc_ros/config/paper_dt0p1.yaml') for n in names)
    assert any(n.endswith('.data/data/share/ament_index/resource_index/packages/dftc_ros')
               for n in names)
    points = next(n for n in names if n.endswith('.dist-info/entry_points.txt'))
    text = zipfile.ZipFile(prefix[1]).read(points).decode()
    assert all(f'{name} = ' in text for name in SCRIPTS), text


def test_the_executables_are_in_bin_and_none_where_ros2_run_looks(prefix):
    bin_ = prefix[0] / 'bin'
    assert sorted(p.name for p in bin_.iterdir()) == sorted(SCRIPTS)
    assert all(os.access(bin_ / name, os.X_OK) for name in SCRIPTS)
    assert not (prefix[0] / 'lib' / 'dftc_ros').exists()   # ros2 pkg executables: nothing
    assert (prefix[0] / 'share' / 'dftc_ros' / 'package.xml').exists()


def test_an_installed_executable_runs_the_installed_copy(prefix, tmp_path):
    site = next((prefix[0] / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site),
               PATH=os.pathsep.join([str(prefix[0] / 'bin'), os.environ['PATH']]))
    code = 'import dftc_ros.sim.cases as c; print(c.__file__, c.config_dir())'
    where = subprocess.run(
        [sys.executable, '-c', code],
        env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    module, config = where.stdout.split()
    assert module.startswith(str(site)), where.stdout + where.stderr
    assert config == str(prefix[0] / 'share' / 'dftc_ros' / 'config')
    # and so a bundled config by name
    done = subprocess.run(['dftc_sim', '--offline', '--params-file', 'paper_dt0p1.yaml',
                           '--t-final', '0.5', '--no-plots', '--quiet', '--out', 'out'],
                          env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / 'out' / 'summary.json').exists()


def test_the_environment_s_own_install_is_left_as_it_was(prefix, tmp_path):
    found = subprocess.run([sys.executable, '-c', 'from importlib import metadata; '
                            "print(metadata.distribution('dftc_ros').locate_file(''))"],
                           cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert found.returncode == 0, found.stderr
