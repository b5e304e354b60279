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

"""ament_python set-up of dftc_ros: the nodes, dftc_sim, and the bundled configs."""

from glob import glob
from pathlib import Path
import re

from setuptools import find_packages, setup
from setuptools.command.develop import develop
from setuptools.command.install_scripts import install_scripts

package_name = 'dftc_ros'
# The version has one source, package.xml; dftc_ros.__version__ and CHANGELOG.rst follow it
# (test/test_packaging.py checks all three).
version = re.search(r'<version>([^<]+)</version>',
                    (Path(__file__).parent / 'package.xml').read_text()).group(1)

CONSOLE_SCRIPTS = {
    'trajectory_publisher': 'dftc_ros.nodes.trajectory_publisher:main',
    'fts_controller': 'dftc_ros.nodes.fts_controller:main',
    'lgvi_plant': 'dftc_ros.nodes.lgvi_plant:main',
    'rotorpy_plant': 'dftc_ros.nodes.rotorpy_plant:main',
    'dftc_sim': 'dftc_ros.sim.cli:main',
    'dftc_monte_carlo': 'dftc_ros.sim.monte_carlo:main',
    'dftc_bringup': 'dftc_ros.sim.bringup:main',
    'dftc_campaign': 'dftc_ros.sim.campaign:main',
}


def _direct(script_name, contents):
    """
    Return an entry-point script that imports its function at once, as pip's wrappers do.

    setuptools' wrapper reads importlib.metadata first (~50 ms of imports), where a Ctrl-C is
    a KeyboardInterrupt that CPython may swallow in an import lock's callback, and the node
    then runs on; this one reaches dftc_ros/nodes/__init__.py's SIGINT guard right after the
    interpreter's start-up.
    """
    if script_name not in CONSOLE_SCRIPTS:
        return contents
    text = contents.decode() if isinstance(contents, bytes) else contents
    module, func = CONSOLE_SCRIPTS[script_name].split(':')
    text = (text.splitlines()[0] + '\n'
            f'# dftc_ros entry point {script_name!r} (setup.py writes it)\n'
            f'import sys\n\nfrom {module} import {func}\n\n'
            f"if __name__ == '__main__':\n    sys.exit({func}())\n")
    return text.encode() if isinstance(contents, bytes) else text


class _DirectScripts:
    """A script-writing command of setuptools that writes ``_direct`` scripts."""

    def write_script(self, script_name, contents, *args):
        super().write_script(script_name, _direct(script_name, contents), *args)


class InstallScripts(_DirectScripts, install_scripts):
    """``setup.py install`` (colcon build)."""


class Develop(_DirectScripts, develop):
    """``setup.py develop`` (pip install -e, colcon build --symlink-install)."""


setup(
    name=package_name,
    version=version,
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'LICENSE', 'CHANGELOG.rst']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')
         + glob('config/*.json') + glob('config/*.rviz')),
    ],
    install_requires=['setuptools'],
    # no rosdep key for these (package.xml): pip install 'dftc_ros[rotorpy]' or a
    # pin of dftc_ros/sim/extras.py's EXTRAS, which says it when one is missing
    extras_require={'rotorpy': ['rotorpy==3.0.0'], 'campaign': ['dask[distributed]==2026.11.0']},
    zip_safe=True,
    maintainer='dftc_ros maintainers',
    maintainer_email='dftc-maintainers@example.com',
    description='Discrete-time finite-time-stable position tracking control for ROS 2',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': [f'{k} = {v}' for k, v in CONSOLE_SCRIPTS.items()]},
    cmdclass={'install_scripts': InstallScripts, 'develop': Develop},
)
