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

"""The optional dependencies (setup.py's extras): without one, one line says how to get it."""

from contextlib import contextmanager

from dftc_ros.sim import UsageError

#: Module -> the pip requirement that provides it (setup.py's extras_require, by extra name).
EXTRAS = {'rotorpy': 'rotorpy==3.0.0', 'distributed': 'dask[distributed]==2026.11.0'}


class MissingExtraError(UsageError, ImportError):
    """An optional dependency is not installed: reported in one line, exit code 2."""


@contextmanager
def extra(module: str):
    """
    Turn the import of a missing ``module`` into a :class:`MissingExtraError`.

    The message names the pip install (``EXTRAS``); any other import error passes as it is
    (e.g. rotorpy installed without one of its own dependencies).
    """
    try:
        yield
    except ModuleNotFoundError as error:
        if (error.name or '').split('.')[0] != module:
            raise
        raise MissingExtraError(f'{module} is not installed: pip install {EXTRAS[module]}'
                                ) from None
