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
The envelope study's files from its campaign (docs/envelope.md), in a source checkout.

    dftc_campaign docs/envelope.yaml --out results/envelope
    dftc_campaign docs/envelope_corners_gusts.yaml --out results/envelope_corners_gusts
    python -m dftc_ros.sim.envelope results/envelope results/envelope_corners_gusts

copies the campaigns' ``results.csv`` (and the first's heat map) to ``docs/envelope/``, writes
the tables of docs/envelope.md and the ``FLOWN`` block of ``dftc_ros/core/envelope.py`` from
the first; the second's tables go to docs/envelope.md only.
"""

from __future__ import annotations

import csv
from pathlib import Path
import re
import shutil
import sys

from dftc_ros.core import envelope

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / 'docs' / 'envelope'


def worst(rows) -> dict:
    """{(p, Δt): (steady error m, vehicle, case)} of the worst flight of each setting."""
    flown = {}
    for row in rows:
        key = (float(row['fts_controller.p']), float(row['fts_controller.dt']))
        error = float(row['max_error'])       # the largest ‖b̃‖ over t ≥ t_final/2
        if row['diverged'] == 'True' or row['failed'] == 'True' or error != error:
            error = float('inf')
        if key not in flown or error > flown[key][0]:
            flown[key] = (error, row['rotorpy_plant.vehicle'], row['case'])
    return flown


def read(path) -> list:
    with open(path, newline='', encoding='utf-8') as f:
        return list(csv.DictReader(f))


def table(flown: dict) -> str:
    """Markdown: the worst steady error (mm) of each p (rows) and Δt (columns)."""
    ps = sorted({p for p, _ in flown})
    dts = sorted({dt for _, dt in flown})
    lines = ['| p \\ Δt (s) | ' + ' | '.join(f'{dt:g}' for dt in dts) + ' |',
             '|---|' + '---|' * len(dts)]
    for p in ps:
        cells = []
        for dt in dts:
            error = flown[(p, dt)][0]
            mark = '' if error <= envelope.LIMIT else ' ✗'
            cells.append(f'{error * 1e3:.0f}{mark}')
        lines.append(f'| {p:g} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def case_tables(rows) -> str:
    """Markdown: for each case, the worst of both vehicles and each vehicle's, as table()."""
    parts = []
    for case in dict.fromkeys(r['case'] for r in rows):
        of_case = [r for r in rows if r['case'] == case]
        parts.append(f'`{case}`, worst of both vehicles:\n\n{table(worst(of_case))}')
        for vehicle in sorted({r['rotorpy_plant.vehicle'] for r in of_case}, reverse=True):
            parts.append(f'`{case}`, {vehicle}:\n\n' + table(worst(
                [r for r in of_case if r['rotorpy_plant.vehicle'] == vehicle])))
    return '\n\n'.join(parts)


def replace_block(text: str, begin: str, end: str, body: str) -> str:
    pattern = re.compile(re.escape(begin) + '.*?' + re.escape(end), re.S)
    if not pattern.search(text):
        raise SystemExit(f'no {begin} ... {end} block')
    return pattern.sub(lambda _: f'{begin}\n{body}\n{end}', text)


def main(argv=None) -> int:
    """Write docs/envelope/ and core/envelope.py's FLOWN from a campaign's folder."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) not in (1, 2):
        print('usage: python -m dftc_ros.sim.envelope CAMPAIGN_OUT [CORNERS_GUSTS_OUT]',
              file=sys.stderr)
        return 2
    out = Path(argv[0])
    DOCS.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(out / 'results.csv', DOCS / 'results.csv')
    shutil.copyfile(out / 'heatmap.png', DOCS / 'heatmap.png')
    flown = worst(read(DOCS / 'results.csv'))
    block = 'FLOWN = {\n' + ''.join(
        f'    ({p!r}, {dt!r}): ({error!r}, {vehicle!r}, {case!r}),\n'
        for (p, dt), (error, vehicle, case) in sorted(flown.items())) + '}'
    module = Path(envelope.__file__)
    module.write_text(replace_block(module.read_text(), '# flown:begin (python -m '
                                    'dftc_ros.sim.envelope writes this block)', '# flown:end',
                                    block))
    rows = read(DOCS / 'results.csv')
    tables = [f'Worst of both vehicles and the three cases:\n\n{table(flown)}'] + [
        f'{vehicle}, worst of the three cases:\n\n'
        + table(worst([r for r in rows if r['rotorpy_plant.vehicle'] == vehicle]))
        for vehicle in sorted({r['rotorpy_plant.vehicle'] for r in rows}, reverse=True)]
    doc = ROOT / 'docs' / 'envelope.md'
    text = replace_block(doc.read_text(), '<!-- table:begin -->', '<!-- table:end -->',
                         '\n\n'.join(tables))
    if len(argv) == 2:
        shutil.copyfile(Path(argv[1]) / 'results.csv', DOCS / 'corners_gusts.csv')
        text = replace_block(text, '<!-- more:begin -->', '<!-- more:end -->',
                             case_tables(read(DOCS / 'corners_gusts.csv')))
    doc.write_text(text)
    print(f'wrote {DOCS}, {module} and {doc}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
