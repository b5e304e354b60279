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

"""docs/api.md stays runnable: its Python blocks run, in order, and print what it says."""

import contextlib
import io
import os
from pathlib import Path
import re

ROOT = Path(__file__).resolve().parents[1]


def test_the_api_examples_run_and_print_what_the_page_says():
    text = (ROOT / 'docs' / 'api.md').read_text()
    blocks = re.findall(r'```python\n(.*?)```', text, re.S)
    assert len(blocks) == 3
    printed = io.StringIO()
    namespace = {}
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(printed):
            for block in blocks:
                exec(compile(block, 'docs/api.md', 'exec'), namespace)  # noqa: S102
    finally:
        os.chdir(cwd)
    lines = printed.getvalue().splitlines()
    error, lyapunov = re.match(r'([\d.e+-]+) m, V = ([\d.e+-]+)$', lines[0]).groups()
    assert float(error) < 1e-9 and float(lyapunov) < 1e-20
    assert lines[0] == '2.8e-13 m, V = 2.1e-25', 'update the numbers quoted in docs/api.md'
    assert lines[1] == 'True (501, 3)'
    diverged, worst = lines[2].split()
    assert diverged == '0' and float(worst) < 1e-6
    assert lines[3] == 'True'
