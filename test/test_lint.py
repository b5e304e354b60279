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

"""Lint is a test: ruff over the package, the tests and the benchmarks (config: .ruff.toml)."""

import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_ruff_finds_nothing():
    # the venv's ruff, as `bash .ci/dev lint` runs it
    done = subprocess.run([sys.executable, '-m', 'ruff', 'check', '--no-cache',
                           'dftc_ros', 'test', 'bench'],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f'ruff check failed:\n{done.stdout}{done.stderr}'
