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

"""dftc_ros: discrete-time finite-time-stable position tracking control for ROS 2 Jazzy."""


def __getattr__(name):
    # __version__ on demand: importing the package stays instant (a node's first Ctrl-C
    # window is its imports), and importlib.metadata is read only by who asks.
    if name == '__version__':
        from importlib import metadata
        try:
            return metadata.version('dftc_ros')       # package.xml's, through setup.py
        except metadata.PackageNotFoundError:      # pragma: no cover - a bare source tree
            return '0+unknown'
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
