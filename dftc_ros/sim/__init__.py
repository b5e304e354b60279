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

"""The ``dftc_sim`` program: runs scenarios offline (core only) or over ROS 2 topics."""

from dftc_ros.core.errors import DftcError


class RunFailedError(DftcError):
    """A run that did not complete (a node died, a time-out, an incomplete bag): exit code 1."""


class UsageError(DftcError):
    """A mistake on the command line or in a file: reported in one line, exit code 2."""
