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

"""The README says what the code is: its parameter tables, its modules and their layering."""

import ast
import builtins
from pathlib import Path
import re

from dftc_ros.core.params import markdown_table, NODE_TABLES
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / 'README.md'
PACKAGE = ROOT / 'dftc_ros'
#: Every module of the package, read from the disk: 'config.py', 'core/laws.py', ...
MODULES = sorted(str(path.relative_to(PACKAGE)) for path in PACKAGE.rglob('*.py')
                 if path.name != '__init__.py')


def layout() -> str:
    """Return the README's "Layout and docs" section."""
    return README.read_text().split('## Layout and docs\n')[1].split('\n## ')[0]


def layers() -> list:
    """Return the layers of the README's "Layering:" line, first the one that imports none."""
    line = layout().split('Layering:')[1].split(':')[0]
    return re.findall(r'`(\w+)`', line)


def layer_of(module: str) -> str:
    """Return the layer of 'core/laws.py' ('core') or of a top-level 'config.py' ('config')."""
    return module.split('/')[0].removesuffix('.py')


def test_readme_parameter_tables_are_generated_from_the_code():
    text = README.read_text()
    block = text.split('<!-- params:begin -->')[1].split('<!-- params:end -->')[0]
    for node in NODE_TABLES:
        assert markdown_table(node) in block, f'README table of {node} is stale: ' \
            'regenerate it with python -m dftc_ros.core.params'


@pytest.mark.parametrize('module', MODULES)
def test_the_layout_section_names_every_module(module):
    # a module is named in the item of its folder: "- `dftc_ros/core/`" ... "`laws.py`"
    folder, _, name = module.rpartition('/')
    items = layout().split('\n- ')
    if folder:
        item = next((i for i in items if i.startswith(f'`dftc_ros/{folder}/`')), '')
        assert f'`{name}`' in item, f'README "Layout and docs" does not name dftc_ros/{module}'
    else:
        assert any(i.startswith(f'`dftc_ros/{name}`') for i in items), module


def imported_layers(path: Path) -> set:
    """Return the dftc_ros layers that the module at ``path`` imports, at any depth."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        names = [alias.name for alias in node.names] if isinstance(node, ast.Import) else \
            [node.module or ''] if isinstance(node, ast.ImportFrom) and not node.level else []
        if isinstance(node, ast.ImportFrom) and node.level:     # from . import x, from .. import
            base = path.relative_to(PACKAGE).parts[:-node.level]
            names = ['.'.join(('dftc_ros', *base, *filter(None, [node.module])))]
        found |= {name.split('.')[1] for name in names
                  if name.startswith('dftc_ros.') and name.count('.') >= 1}
    return found


def test_the_layering_line_names_every_layer():
    assert sorted(layers()) == sorted({layer_of(module) for module in MODULES})


@pytest.mark.parametrize('module', MODULES)
def test_no_import_breaks_the_stated_layering(module):
    order = layers()
    own = order.index(layer_of(module))
    above = {layer for layer in imported_layers(PACKAGE / module)
             if layer in order and order.index(layer) > own}
    assert not above, f'dftc_ros/{module} ({order[own]}) imports {sorted(above)}, a later layer'


def test_every_name_the_layout_section_gives_exists():
    # `PreviewBuffer` was named here long after it had gone
    defined = set(dir(builtins))
    for module in MODULES:
        for node in ast.parse((PACKAGE / module).read_text()).body:
            if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
                defined.add(node.name)
            elif isinstance(node, ast.Assign):
                defined |= {t.id for t in node.targets if isinstance(t, ast.Name)}
    names = set(re.findall(r'`([A-Z][a-z]+[A-Z]\w*|[A-Z][a-z]+)`', layout()))
    assert names - defined == set()
