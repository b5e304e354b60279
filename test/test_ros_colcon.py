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

"""``colcon build`` installs the package the ROS way, and ``ros2 run``'s executable works."""

import os
import signal
import subprocess
import sys

from conftest import REPO, wait_until
import pytest

pytestmark = pytest.mark.ros

EXECUTABLES = ('trajectory_publisher', 'fts_controller', 'lgvi_plant', 'rotorpy_plant',
               'dftc_sim', 'dftc_bringup', 'dftc_monte_carlo')


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    root = tmp_path_factory.mktemp('colcon')
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    result = subprocess.run(
        [colcon, 'build', '--base-paths', REPO, '--build-base', str(root / 'build'),
         '--install-base', str(root / 'install')],
        cwd=root, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    return root / 'install'


def sourced(install, command):
    """Run ``command`` in bash after ``source install/setup.bash``, as a ROS user would."""
    return ['bash', '-c', f'source {install}/setup.bash && {command}']


def test_colcon_installs_executables_and_configs(install):
    lib = install / 'dftc_ros' / 'lib' / 'dftc_ros'
    for name in EXECUTABLES:
        assert os.access(lib / name, os.X_OK), name
        # setup.py's scripts, not setuptools' (importlib.metadata first: a Ctrl-C window)
        assert 'importlib' not in (lib / name).read_text(), name
    config = install / 'dftc_ros' / 'share' / 'dftc_ros' / 'config'
    assert {p.name for p in config.glob('*.yaml')} >= {
        'paper_dt0p01.yaml', 'paper_dt0p05.yaml', 'paper_dt0p1.yaml', 'enu_helix.yaml',
        'rotorpy_helix.yaml'}
    # the viewers' layouts (docs/views.md) are installed beside them
    assert {p.name for p in config.iterdir()} >= {
        'foxglove_layout.json', 'plotjuggler_layout.xml', 'views.rviz', 'fastdds_discovery.xml'}
    marker = install / 'dftc_ros' / 'share' / 'ament_index' / 'resource_index' / 'packages'
    assert (marker / 'dftc_ros').exists()
    assert (install / 'dftc_ros' / 'share' / 'dftc_ros' / 'package.xml').exists()


def test_sourced_workspace_imports_the_installed_copy(install):
    # cwd outside the source tree: ``python -c`` puts the cwd first on sys.path
    result = subprocess.run(
        sourced(install, 'python -c "import dftc_ros; print(dftc_ros.__file__)"'),
        capture_output=True, text=True, timeout=60, cwd=install)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().startswith(str(install)), result.stdout


def test_installed_controller_runs_like_ros2_run(install, probe, tmp_path):
    share = install / 'dftc_ros' / 'share' / 'dftc_ros' / 'config' / 'paper_dt0p01.yaml'
    exe = install / 'dftc_ros' / 'lib' / 'dftc_ros' / 'fts_controller'
    log = open(tmp_path / 'controller.log', 'wb')
    process = subprocess.Popen(sourced(install, f'exec {exe} --ros-args --params-file {share}'),
                               stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                               cwd=install)
    try:
        wait_until(lambda: 'fts_controller' in probe.node.get_node_names(), 20,
                   'the installed fts_controller to appear in the graph')
        os.killpg(process.pid, signal.SIGINT)
        assert process.wait(10) == 0
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        log.close()
    text = (tmp_path / 'controller.log').read_text()
    assert 'discrete FTS law' in text
    assert 'Traceback' not in text


def test_colcon_test_counts_the_ament_linters(install):
    # what a ROS package reviewer runs: colcon test (here the ament_flake8 and ament_pep257
    # tests, pytest's marker "linter"; the whole suite is the README's test command) and
    # colcon test-result --verbose over the same build base
    root = install.parent
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    tested = subprocess.run(
        [colcon, 'test', '--base-paths', REPO, '--build-base', str(root / 'build'),
         '--install-base', str(install), '--pytest-args', '-m', 'linter'],
        cwd=root, capture_output=True, text=True, timeout=300)
    assert tested.returncode == 0, tested.stdout + tested.stderr
    result = subprocess.run(
        [colcon, 'test-result', '--test-result-base', str(root / 'build'), '--verbose'],
        cwd=root, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
    assert 'Summary: 2 tests, 0 errors, 0 failures, 0 skipped' in result.stdout, result.stdout
