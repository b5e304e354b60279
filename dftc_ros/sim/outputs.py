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

"""Files of a run: run.csv, summary.json, and the Table I files table1.md / table1.json."""

from __future__ import annotations

import json
import math
from pathlib import Path
import shutil

from dftc_ros.core.laws import SCHEME_TITLES
from dftc_ros.core.simulate import CSV_COLUMNS, Run
import numpy as np

TABLE1_KEYS = ('scheme', 'dt', 't_final', 'dV_max', 'final_position_error', 'max_thrust')
#: What one run writes into its folder (files, then folders): cleared before it starts.
RUN_OUTPUTS = ('run.csv', 'summary.json', 'errors_thrust.png', 'timing.json', 'params.yaml',
               'logs', 'bag')


def clear_outputs(directory, names=RUN_OUTPUTS) -> None:
    """
    Delete ``names`` (files or folders) in ``directory``, if there.

    A run clears its outputs before it starts: when it fails, the folder holds only what it
    wrote (its logs, its bag), never the results of an earlier run beside them.
    """
    directory = Path(directory)
    for name in names:
        path = directory / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()


def write_run(run: Run, directory, mode: str) -> dict:
    """
    Write ``run.csv`` and ``summary.json`` into ``directory``; return the summary.

    The summary is ``run.summary()`` with ``mode`` (``offline`` or ``ros``) added; run.csv
    holds the recorded samples at full precision (%.17g), columns ``CSV_COLUMNS``.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    np.savetxt(directory / 'run.csv', run.table(), delimiter=',', header=','.join(CSV_COLUMNS),
               comments='', fmt='%.17g')
    summary = run.summary() | {'mode': mode}
    (directory / 'summary.json').write_text(json.dumps(_json_safe(summary), indent=2) + '\n')
    return summary


def write_table1(rows: list[dict], directory) -> None:
    """Write ``table1.json`` (a list of rows with the Table I keys) and ``table1.md``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    table = [{key: row[key] for key in TABLE1_KEYS} | {'diverged': row.get('diverged', False)}
             for row in rows]
    (directory / 'table1.json').write_text(json.dumps(_json_safe(table), indent=2) + '\n')
    lines = ['| Tracking control scheme | Δt (s) | t_f (s) | ΔV_max | final ‖b̃‖ (m) '
             '| max ‖F‖ (N) |', '|---|---|---|---|---|---|']
    for row in table:
        note = ' (diverged)' if row['diverged'] else ''
        lines.append(
            f"| {SCHEME_TITLES.get(row['scheme'], row['scheme'])}{note} | {row['dt']:g} "
            f"| {row['t_final']:g} | {_fmt(row['dV_max'])} | {_fmt(row['final_position_error'])} "
            f"| {_fmt(row['max_thrust'], '.2f')} |")
    (directory / 'table1.md').write_text('\n'.join(lines) + '\n')


def _fmt(value, spec='.4e'):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return 'n/a'
    return format(value, spec)


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
