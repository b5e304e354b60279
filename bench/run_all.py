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
Run the benchmarks of bench/, write bench/results.json and refresh docs/benchmarks.md.

Usage::

    bash .ci/dev bench                  # every benchmark (this file, via the venv)
    bash .ci/dev bench --only law_step  # one of them; the others' figures are kept
    bash .ci/dev bench --quick          # fewer repeats, for a smoke run
    bash .ci/dev bench --list

A benchmark is a module of bench/ listed in ``BENCHMARKS`` with ``NAME``, ``TITLE`` and
``run(quick) -> list[common.Figure]``. It measures our figure and its baseline in the same
run and never asserts a speed. To add one (e.g. the ROS loop, latency or start-up figures of
issue 5), write ``bench/<module>.py`` with those three names and append the module name
here; its figures then appear in results.json and docs/benchmarks.md with their command.
"""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path
import sys
import time

from common import machine

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
RESULTS = BENCH / 'results.json'
DOCS = ROOT / 'docs' / 'benchmarks.md'

# Module names in bench/, in the order of issue 5's targets. The ROS ones start node
# processes on random domains of their own (bench/ros_common.py).
BENCHMARKS = ('law_step', 'batch_sim', 'cdr_codec', 'ros_pingpong', 'ros_loop', 'ros_latency',
              'ros_latency_timer', 'external_odometry', 'campaign')


def load(names):
    modules = {}
    for name in names:
        module = importlib.import_module(name)
        modules[module.NAME] = module
    return modules


def run(modules: dict, only, quick: bool) -> dict:
    """{benchmark: {'title', 'seconds', 'figures': {name: figure json}}} of the chosen ones."""
    done = {}
    for key, module in modules.items():
        if only and key not in only:
            continue
        print(f'bench: {key}: {module.TITLE}', flush=True)
        start = time.perf_counter()
        figures = module.run(quick)
        seconds = time.perf_counter() - start
        done[key] = {'title': module.TITLE, 'seconds': round(seconds, 2),
                     'measured_at': time.strftime('%Y-%m-%dT%H:%M:%S%z'),
                     'figures': {f.name: f.as_json() for f in figures}}
        for f in figures:
            print(f'  {f.name:32s} {f.value:10.3f} {f.unit:<18s} baseline {f.baseline:10.3f}'
                  f'  x{_ratio(f.ratio)}', flush=True)
    return done


def merge(previous: dict, done: dict, here: dict, quick: bool) -> dict:
    """Keep the benchmarks not re-run, if they were measured on this machine."""
    benchmarks = {}
    if previous.get('machine', {}).get('cpu') == here['cpu']:
        benchmarks.update(previous.get('benchmarks', {}))
    elif previous:
        print('bench: results.json came from another machine; its figures are dropped')
    benchmarks.update(done)
    return {'machine': here, 'quick': quick, 'benchmarks': benchmarks,
            'figures': {name: figure for b in benchmarks.values()
                        for name, figure in b['figures'].items()}}


def _number(x: float) -> str:
    if x == 0.0:
        return '0'
    if abs(x) >= 100:
        return f'{x:,.0f}'
    return f'{x:.3g}' if abs(x) < 10 else f'{x:.1f}'


def markdown(results: dict) -> str:
    """docs/benchmarks.md from results.json."""
    m = results['machine']
    lines = [
        '# Benchmarks',
        '',
        '<!-- Written by bench/run_all.py from bench/results.json; edit those, not this. -->',
        '',
        'Every figure is measured by a benchmark command, together with its baseline in the '
        'same run. **Ratio** is how many times better than the baseline: baseline/ours for a '
        'time, ours/baseline for a rate. Benchmarks measure and report; they do not pass or '
        'fail, and no test times anything. The targets are those of issue 5.',
        '',
        'All of them again: `bash .ci/dev bench` (`--quick` for fewer repeats). One of them: '
        'the command under its heading; it refreshes those rows and keeps the others.',
        '',
        '## Machine',
        '',
        f'- CPU: {m["cpu"]}, {m["cores"]} cores ({m["usable_cores"]} usable)',
        f'- {m["python"]}, numpy {m["numpy"]}, {m["os"]}',
        f'- load average (1, 5, 15 min) when the last run started: '
        f'{m["load_average_1_5_15_min"]}; the machine is shared, so rates vary by some tens '
        'of per cent between runs',
    ]
    if results.get('quick'):
        lines.append('- **quick run** (fewer repeats): a smoke run, not the published figures')
    for key, bench in results['benchmarks'].items():
        figures = bench['figures'].values()
        lines += ['', f'## {bench["title"]}', '',
                  f'Measured {bench["measured_at"]} in {bench["seconds"]:.0f} s.', '',
                  '| Figure | Ours | Baseline | Ratio | Target | Reproduce |',
                  '|---|---|---|---|---|---|']
        for f in figures:
            lines.append(
                f'| `{f["name"]}` | {_number(f["value"])} {f["unit"]} | '
                f'{_number(f["baseline"])} {f["unit"]} | {_ratio(f["ratio"])}× | '
                f'{f["target"] or "–"} | `{f["command"]}` |')
        lines.append('')
        lines += [f'- `{f["name"]}`: {f["title"]}; baseline: {f["baseline_name"]}.'
                  for f in figures]
        module = importlib.import_module(next(name for name in BENCHMARKS
                                              if importlib.import_module(name).NAME == key))
        paragraphs = module.__doc__.split('\n\n')
        lines += ['', 'Method: ' + ' '.join(paragraphs[1].split()), '']
        # a paragraph "Limits: ..." of the docstring says what bounds a figure short of its target
        lines += [' '.join(p.split()) + '\n' for p in paragraphs[2:] if p.startswith('Limits:')]
        details = {name: f['details'] for name, f in bench['figures'].items()}
        keys = sorted({k for d in details.values() for k in d})
        lines += ['<details><summary>Details</summary>', '',
                  '| Figure | ' + ' | '.join(keys) + ' |',
                  '|---' * (len(keys) + 1) + '|']
        for name, d in details.items():
            cells = [_cell(d.get(k, '')) for k in keys]
            lines.append(f'| `{name}` | ' + ' | '.join(cells) + ' |')
        lines += ['', '</details>']
    return '\n'.join(lines) + '\n'


def _ratio(x: float) -> str:
    """One decimal, two significant digits below 1 (target 3 is a ratio of 0.8)."""
    return f'{x:.2g}' if abs(x) < 1 else f'{x:.1f}'


def _cell(value) -> str:
    if isinstance(value, float):
        return _number(value)
    return str(value)


def main(argv=None) -> int:
    modules = load(BENCHMARKS)
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--only', nargs='+', choices=sorted(modules), metavar='NAME',
                    help=f'run only these ({", ".join(modules)})')
    ap.add_argument('--quick', action='store_true', help='fewer repeats (smoke run)')
    ap.add_argument('--list', action='store_true', help='list the benchmarks and exit')
    args = ap.parse_args(argv)
    if args.list:
        for key, module in modules.items():
            print(f'{key:12s} {module.TITLE}')
        return 0
    here = machine()
    done = run(modules, args.only, args.quick)
    previous = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    results = merge(previous, done, here, args.quick)
    RESULTS.write_text(json.dumps(results, indent=2, ensure_ascii=False) + '\n')
    DOCS.parent.mkdir(parents=True, exist_ok=True)
    DOCS.write_text(markdown(results))
    print(f'bench: wrote {RESULTS.relative_to(ROOT)} and {DOCS.relative_to(ROOT)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
