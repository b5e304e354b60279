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

"""The README's parameter tables are the table the code reads, not a copy that drifts."""

from pathlib import Path

from dftc_ros.core.params import markdown_table, NODE_TABLES

README = Path(__file__).resolve().parents[1] / 'README.md'


def test_readme_parameter_tables_are_generated_from_the_code():
    text = README.read_text()
    block = text.split('<!-- params:begin -->')[1].split('<!-- params:end -->')[0]
    for node in NODE_TABLES:
        assert markdown_table(node) in block, f'README table of {node} is stale: ' \
            'regenerate it with python -m dftc_ros.core.params'
