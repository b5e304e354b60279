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
``dftc_campaign``: a grid of offline flights on a Dask cluster, resumable, one row per flight.

Examples
--------
    dftc_campaign docs/campaign_example.yaml --out results/campaign   # a worker per core here
    dftc_campaign SPEC.yaml --out results/c --workers 2
    dftc_campaign SPEC.yaml --out results/c --scheduler tcp://10.0.0.5:8786  # dask scheduler

A spec (YAML) names the plant (``lgvi`` or ``rotorpy``), the ``params_file`` (a path or a
bundled config, as ``dftc_sim --params-file``), ``t_final`` (s), a ``grid`` of
``NODE.PARAMETER: [values]`` (every combination is flown; ``NODE.dt`` sets the Δt of the three
nodes, as ``dftc_sim --dt``; ``rotorpy_plant.vehicle`` also sets the controller's mass to the
vehicle's, as a user gives it, its thrust limit left as the spec has it), optional named
``cases`` ({name: {NODE.PARAMETER: value}}, each crossed with the grid: initial offsets, wind,
seeds), the stream model's axes ``stream.latency``, ``stream.jitter``, ``stream.seed``,
``stream.tick_delay`` (odometry that reaches the controller late: ``core.flight.Stream``; a
grid or case key like the others) and an optional heat map
``plot: {value: max_error, x: fts_controller.dt, y: fts_controller.p}``.

Each flight is ``dftc_sim --offline`` of its settings (the same loop, the same numbers) on a
worker. Every finished flight is appended to ``journal.jsonl`` in ``--out`` at once, keyed by
a hash of its settings; a restart with the same spec and ``--out`` flies only the flights
missing there, and a different spec in that ``--out`` is refused naming the key that differs.
A flight that raises is a row with its reason. ``results.csv`` (in the spec's grid order,
floats as ``repr``), ``campaign.json`` and ``heatmap.png`` are written at the end.

"""

from __future__ import annotations

import argparse
from contextlib import contextmanager
import csv
from dataclasses import asdict, dataclass, replace
import hashlib
import importlib.metadata
import itertools
import json
import logging
import math
import os
from pathlib import Path
import sys
import time

from dftc_ros.config import run_nodes, scenario_of
from dftc_ros.core.errors import DftcError, InvalidParameterError
from dftc_ros.core.flight import fly_stream, Stream
from dftc_ros.core.model import dot, norm
from dftc_ros.core.params import NODE_TABLES, unknown_parameter
from dftc_ros.core.settings import NODE_SETTINGS
from dftc_ros.core.simulate import run_scenario
from dftc_ros.sim import RunFailedError, UsageError
from dftc_ros.sim.cases import case_params, PAPER_CASES
from dftc_ros.sim.extras import extra
import numpy as np
import yaml

#: The stream model's axes (``core.flight.Stream``), spec keys ``stream.NAME``: the odometry's
#: constant latency and jitter (s), its seed, a starved controller's late ticks (s).
STREAM_FIELDS = ('latency', 'jitter', 'seed', 'tick_delay')
#: The keys a spec may have.
SPEC_KEYS = ('plant', 'params_file', 't_final', 'grid', 'cases', 'plot')
#: The plant of a spec -> its node.
PLANTS = {'lgvi': 'lgvi_plant', 'rotorpy': 'rotorpy_plant'}
#: The parameters file of a spec without one (dftc_sim's defaults).
DEFAULT_PARAMS = {'lgvi': PAPER_CASES[0][0], 'rotorpy': 'rotorpy_helix.yaml'}
#: The figures of a flight, in the columns of results.csv (SI units; tilt in deg).
FIGURES = ('rms_error', 'max_error', 'final_error', 'max_thrust', 'max_tilt', 'dv_max',
           'max_vehicle_tilt')
UNITS = {'rms_error': 'm', 'max_error': 'm', 'final_error': 'm', 'max_thrust': 'N',
         'max_tilt': 'deg', 'dv_max': '1', 'max_vehicle_tilt': 'deg'}
#: The columns after the figures.
OUTCOME = ('diverged', 'failed', 'reason', 'key')
JOURNAL, RESULTS, ABOUT, HEATMAP = 'journal.jsonl', 'results.csv', 'campaign.json', 'heatmap.png'
#: Re-runs of a task that raised outside the flight (a flight's own error is its row); a
#: worker that dies is the scheduler's business: its tasks go to another worker, up to
#: ``distributed.scheduler.allowed-failures`` deaths (3) before a flight counts as failed.
RETRIES = 2


@dataclass(frozen=True, eq=False)
class Flight:
    """
    One flight of a campaign.

    Attributes
    ----------
    axes : dict
        {column: value}: the case's name (if the spec has cases) and the grid's values.
    params : dict
        {node: {parameter: value}} of the three nodes of the run, checked to fit together.
    key : str
        Hash of the plant and ``params``: the flight's name in the journal and on the cluster.

    """

    axes: dict
    params: dict
    key: str


@dataclass(frozen=True, eq=False)
class Campaign:
    """A spec made into flights: ``flights`` in the grid's order, ``columns`` their axes."""

    spec: dict
    plant: str
    columns: tuple
    flights: tuple
    plot: dict | None


def load_spec(path) -> dict:
    """
    Read a spec file.

    Raises
    ------
    UsageError
        If it cannot be read or is not a YAML mapping.

    """
    try:
        spec = yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except OSError as error:
        raise UsageError(f'spec {str(path)!r} cannot be read: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise UsageError(f'spec {str(path)!r}: not valid YAML: '
                         f'{" ".join(str(error).split())}') from None
    if not isinstance(spec, dict):
        raise UsageError(f'spec {str(path)!r} must be a mapping of {", ".join(SPEC_KEYS)}')
    return spec


def plan(spec: dict) -> Campaign:
    """
    Check a spec and expand it into its flights (cases outermost, then the grid in order).

    Raises
    ------
    UsageError
        For an unknown key, a NODE.PARAMETER that no node of the run has, a value outside
        its range, settings that do not fit together, or two flights of the same settings.

    """
    for key in spec:
        if key not in SPEC_KEYS:
            raise UsageError(f'spec: unknown key {key!r}; expected {", ".join(SPEC_KEYS)}')
    plant = spec.get('plant')
    if plant not in PLANTS:
        raise UsageError(f"spec: plant must be one of {', '.join(PLANTS)}, got {plant!r}")
    t_final = spec.get('t_final')
    if t_final is not None and (isinstance(t_final, bool) or not isinstance(t_final, (int, float))
                                or not 0.0 < t_final < math.inf):
        raise UsageError(f'spec: t_final must be a number of seconds > 0, got {t_final!r}')
    params_file = spec.get('params_file', DEFAULT_PARAMS[plant])
    try:
        base = case_params(params_file, t_final=t_final)
    except InvalidParameterError as error:
        raise UsageError(f'spec: params_file: {error}') from None
    nodes = run_nodes(PLANTS[plant])
    grid = _mapping(spec.get('grid', {}), 'grid')
    for name, values in grid.items():
        _node_parameter(name, nodes, 'grid')
        if not isinstance(values, list) or not values:
            raise UsageError(f'spec: grid.{name} must be a non-empty list of values')
    cases = _mapping(spec.get('cases') or {}, 'cases')
    for name, changes in cases.items():
        for key in _mapping(changes or {}, f'cases.{name}'):
            _node_parameter(key, nodes, f'cases.{name}')
    columns = (('case',) if cases else ()) + tuple(grid)
    flights = _expand(plant, {node: base[node] for node in nodes}, grid, cases)
    plot = spec.get('plot')
    if plot is not None:
        plot = _mapping(plot, 'plot')
        if set(plot) != {'value', 'x', 'y'} or plot['value'] not in FIGURES or not (
                {plot['x'], plot['y']} <= set(columns)) or plot['x'] == plot['y']:
            raise UsageError(f'spec: plot must be {{value: one of {", ".join(FIGURES)}, x: AXIS, '
                             f'y: AXIS}} with two different axes of {", ".join(columns)}; '
                             f'got {plot}')
    normal = {'plant': plant, 'params_file': str(params_file), 't_final': t_final,
              'grid': grid, 'cases': cases, 'plot': plot}
    return Campaign(normal, plant, columns, flights, plot)


def _expand(plant: str, base: dict, grid: dict, cases: dict) -> tuple[Flight, ...]:
    """Every case (or none) crossed with every combination of the grid, each flight checked."""
    flights, seen = [], {}
    for case, changes in (cases or {None: {}}).items():
        for values in itertools.product(*grid.values()):
            axes = dict(zip(grid, values))
            params = base
            for key, value in list((changes or {}).items()) + list(axes.items()):
                params = _set(params, key, value)
            if case is not None:
                axes = {'case': case} | axes
            flight = _flight(plant, params, axes)
            if flight.key in seen:
                raise UsageError(f'spec: flights {seen[flight.key]} and {axes} have the same '
                                 'settings')
            seen[flight.key] = axes
            flights.append(flight)
    return tuple(flights)


def _mapping(value, where: str) -> dict:
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise UsageError(f'spec: {where} must be a mapping with names as keys, got {value!r}')
    return value


def _node_parameter(key: str, nodes, where: str) -> tuple[str, str]:
    node, _, name = key.partition('.')
    if node == 'stream':
        if name not in STREAM_FIELDS:
            raise UsageError(f'spec: {where}: {key!r}: the stream model has '
                             f'{", ".join("stream." + f for f in STREAM_FIELDS)}')
        return node, name
    if node not in nodes:
        raise UsageError(f'spec: {where}: {key!r} is not NODE.PARAMETER of a node of this '
                         f'run ({", ".join(nodes)})')
    if name not in NODE_TABLES[node]:
        raise UsageError(f'spec: {where}: {unknown_parameter(node, name)}')
    return node, name


def _set(params: dict, key: str, value) -> dict:
    """Copy ``params`` with NODE.PARAMETER ``key`` set (dt in all nodes, a vehicle's mass)."""
    node, _, name = key.partition('.')
    if node == 'stream':
        return dict(params) | {'stream': _stream(params.get('stream', Stream()), key, name,
                                                 value)}
    changes = {node: {name: value}}
    if name == 'dt':
        changes = {other: {'dt': value} for other in params}
    elif node == 'rotorpy_plant' and name == 'vehicle':
        from dftc_ros.sim.quadrotor import VEHICLES
        if value in VEHICLES:  # (max_thrust stays: 0 is thrust_to_weight x this weight)
            changes['fts_controller'] = {'mass': float(VEHICLES[value]['mass'])}
    merged = dict(params)
    try:
        for other, change in changes.items():
            merged[other] = merged[other].changed(change, running=False)
    except InvalidParameterError as error:
        raise UsageError(f'spec: {key} = {value!r}: {error}') from None
    return merged


def _stream(stream: Stream, key: str, name: str, value) -> Stream:
    """Copy ``stream`` with ``name`` set, checked: seconds ≥ 0, an integer seed."""
    good = (isinstance(value, int) and value >= 0 if name == 'seed' else
            isinstance(value, (int, float)) and math.isfinite(value) and 0.0 <= value <= 10.0)
    if isinstance(value, bool) or not good:
        what = 'an integer >= 0' if name == 'seed' else 'a number of seconds in [0, 10]'
        raise UsageError(f'spec: {key} = {value!r}: must be {what}')
    return replace(stream, **{name: value})


def _flight(plant: str, params: dict, axes: dict) -> Flight:
    stream = params.get('stream', Stream())
    params = {node: settings for node, settings in params.items() if node != 'stream'}
    try:
        if plant == 'rotorpy':
            from dftc_ros.sim.quadrotor import rotorpy_scenario
            rotorpy_scenario(params)
        else:
            scenario_of(params)
    except InvalidParameterError as error:
        where = ', '.join(f'{k} = {v!r}' for k, v in axes.items()) or 'the flight'
        raise UsageError(f'spec: {where}: {error}') from None
    values = {node: _plain(settings.as_parameters()) for node, settings in params.items()}
    if stream != Stream():   # (only then in the key: the journals of campaigns without it hold)
        values['stream'] = asdict(stream)
    text = json.dumps({'plant': plant, 'params': values}, sort_keys=True)
    return Flight(axes, values, hashlib.sha256(text.encode()).hexdigest()[:16])


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return list(value) if isinstance(value, tuple) else value


# --- one flight, on a worker -----------------------------------------------------------------

def fly_flight(plant: str, params: dict) -> dict:
    """
    Fly one flight offline, as ``dftc_sim --offline`` does; return its row's outcome.

    Never raises: an exception is a row with ``failed`` true, NaN figures and its reason.
    """
    try:
        stream = Stream(**params['stream']) if 'stream' in params else None
        settings = {node: NODE_SETTINGS[node](**values) for node, values in params.items()
                    if node != 'stream'}
        if plant == 'rotorpy':
            from dftc_ros.sim.quadrotor import rotorpy_run
            run, flight = rotorpy_run(settings, stream)
            return figures(run, settings['fts_controller'].gravity) | {
                'max_vehicle_tilt': flight.max_vehicle_tilt}
        elif stream is not None:   # the controller's loop through the stream model
            scenario = scenario_of(settings)
            run = fly_stream(scenario.controller, scenario.plant, scenario.trajectory,
                             stream).run(scenario.controller.scheme, scenario.plant.dt,
                                         scenario.plant.t_final)
        else:
            run = run_scenario(scenario_of(settings))
        return figures(run, settings['fts_controller'].gravity)
    except Exception as error:  # noqa: BLE001 - a flight that raises is a row, not a crash
        return failed_row(f'{type(error).__name__}: {error}')


def figures(run, gravity) -> dict:
    """
    Return the figures of a recorded one-vehicle :class:`Run`, ``diverged`` and ``reason``.

    ``rms_error`` and ``max_error``: of ‖b̃_k‖ over t_k ≥ t_final/2, m (the steady part, as in
    docs/comparison.md); ``final_error``, ``max_thrust`` (N) and ``dv_max``: those of
    summary.json; ``max_tilt``: the largest angle of the force from the direction opposite to
    ``gravity``, deg (the attitude the law asks of a quadrotor: its thrust axis);
    ``max_vehicle_tilt``: NaN here (a point mass has none; rotorpy's flights give the
    vehicle's own, at the ticks).
    """
    summary = run.summary()
    t, force = run.series['t'], run.series['force']
    error = norm(run.series['position_error'])[t >= run.t_final / 2.0 - 1e-9]
    up = -np.asarray(gravity, dtype=float) / float(norm(np.asarray(gravity, dtype=float)))
    thrust = norm(force)
    cosine = np.clip(dot(force, up) / np.where(thrust > 0.0, thrust, np.nan), -1.0, 1.0)
    return {'rms_error': float(np.sqrt(np.mean(error ** 2))) if error.size else math.nan,
            'max_error': _peak(error), 'final_error': _number(summary['final_position_error']),
            'max_thrust': _number(summary['max_thrust']),
            'max_tilt': _peak(np.degrees(np.arccos(cosine))),
            'dv_max': float(summary['dV_max']), 'max_vehicle_tilt': math.nan,
            'diverged': bool(summary['diverged']),
            'failed': False, 'reason': summary['reason']}


def failed_row(reason: str) -> dict:
    """Return the outcome of a flight that did not complete."""
    return dict.fromkeys(FIGURES, math.nan) | {'diverged': False, 'failed': True,
                                               'reason': reason}


def _peak(values) -> float:
    values = np.asarray(values)[np.isfinite(values)]
    return float(values.max()) if values.size else math.nan


def _number(value) -> float:
    return math.nan if value is None else float(value)


# --- the campaign, on the client --------------------------------------------------------------

def check_out(campaign: Campaign, out: Path) -> dict:
    """
    Return the journal of ``out`` ({key: outcome}) if it belongs to this campaign's spec.

    Raises
    ------
    UsageError
        If ``out`` holds a campaign of another spec (naming the first key that differs).

    """
    about = out / ABOUT
    if about.exists():
        previous = json.loads(about.read_text())['spec']
        differs = _first_difference(previous, _plain(campaign.spec))
        if differs is not None:
            raise UsageError(f'{out} holds a campaign of another spec: {differs} differs '
                             f'(choose another --out, or delete {out})')
    done = {}
    if (out / JOURNAL).exists():
        for line in (out / JOURNAL).read_text().splitlines():
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue  # the last line of a client killed while writing it
            done[entry.pop('key')] = entry
    return done


def _first_difference(a, b, where=''):
    if isinstance(a, dict) and isinstance(b, dict):
        for key in list(a) + [k for k in b if k not in a]:
            differs = _first_difference(a.get(key), b.get(key), f'{where}.{key}' if where
                                        else key)
            if differs is not None:
                return differs
        return None
    return None if a == b else where


def run_campaign(campaign: Campaign, out, client, progress=None) -> dict:
    """
    Fly the flights of ``campaign`` missing from ``out`` on ``client``; write the outputs.

    Returns the statistics written to campaign.json: ``flights``, ``flown`` (this call),
    ``failed``, ``wall_seconds``.
    """
    with extra('distributed'):
        from distributed import as_completed
        from distributed.client import CancelledError
        from distributed.scheduler import KilledWorker
    start = time.monotonic()
    out = Path(out)
    done = check_out(campaign, out)
    out.mkdir(parents=True, exist_ok=True)
    _write_about(campaign, out, {'status': 'running'})
    missing = [f for f in campaign.flights if f.key not in done]
    futures = {client.submit(fly_flight, campaign.plant, flight.params, key=f'flight-{flight.key}',
                             retries=RETRIES): flight for flight in missing}
    failed = sum(1 for f in campaign.flights if done.get(f.key, {}).get('failed'))
    with open(out / JOURNAL, 'a+', encoding='utf-8') as journal:
        if journal.tell() and not _ends_a_line(out / JOURNAL):
            journal.write('\n')  # after the torn line of a client killed while writing it
        for count, future in enumerate(as_completed(futures), 1):
            key = futures[future].key
            try:
                outcome = future.result()
            except KilledWorker as error:  # it killed every worker it was given: a row too
                outcome = failed_row(f'KilledWorker: {error}')
            except CancelledError as error:  # the scheduler went away: nothing is journaled
                raise RunFailedError(f'the cluster lost flight {key} ({error}); run again '
                                     'with the same --out to fly the missing ones') from None
            done[key] = outcome
            failed += outcome['failed']
            journal.write(json.dumps({'key': key} | outcome) + '\n')
            journal.flush()
            future.release()
            if progress is not None:
                progress(count, len(missing), failed, time.monotonic() - start)
    write_results(campaign, done, out / RESULTS)
    if campaign.plot:
        plot_heatmap(campaign, done, out / HEATMAP)
    stats = {'flights': len(campaign.flights), 'flown': len(missing), 'failed': failed,
             'wall_seconds': round(time.monotonic() - start, 3)}
    _write_about(campaign, out, {'status': 'done'} | stats | {'cluster': cluster_of(client)})
    return stats


def _ends_a_line(path: Path) -> bool:
    with open(path, 'rb') as stream:
        stream.seek(-1, os.SEEK_END)
        return stream.read(1) == b'\n'


def write_results(campaign: Campaign, done: dict, path: Path) -> None:
    """Write results.csv: one row per flight in the grid's order, floats as ``repr``."""
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream, lineterminator='\n')
        writer.writerow(campaign.columns + FIGURES + OUTCOME)
        for flight in campaign.flights:
            # (a journal from before a figure was added has none: NaN)
            outcome = dict.fromkeys(FIGURES, math.nan) | done[flight.key] | {'key': flight.key}
            writer.writerow([_cell(flight.axes[c]) for c in campaign.columns]
                            + [_cell(outcome[c]) for c in FIGURES + OUTCOME])


def _cell(value) -> str:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return json.dumps(value)
    return str(value)


def plot_heatmap(campaign: Campaign, done: dict, path: Path) -> None:
    """Draw ``plot.value`` over ``plot.x`` and ``plot.y``, the worst of the other axes."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    value, x, y = (campaign.plot[k] for k in ('value', 'x', 'y'))
    xs = list(dict.fromkeys(_cell(f.axes[x]) for f in campaign.flights))
    ys = list(dict.fromkeys(_cell(f.axes[y]) for f in campaign.flights))
    grid = np.full((len(ys), len(xs)), np.nan)
    for flight in campaign.flights:
        i, j = ys.index(_cell(flight.axes[y])), xs.index(_cell(flight.axes[x]))
        figure = done[flight.key][value]
        if math.isfinite(figure):
            grid[i, j] = np.fmax(grid[i, j], figure)
    finite = grid[np.isfinite(grid)]
    spread = finite.size and finite.min() > 0.0 and finite.max() > 100.0 * finite.min()
    norm_ = matplotlib.colors.LogNorm() if spread else None  # errors span decades
    fig, axis = plt.subplots(figsize=(1.2 * len(xs) + 3.0, 0.6 * len(ys) + 2.5))
    image = axis.imshow(grid, origin='lower', aspect='auto', cmap='viridis', norm=norm_)
    fig.colorbar(image, ax=axis, label=f'{value} ({UNITS[value]})')
    axis.set_xticks(range(len(xs)), xs)
    axis.set_yticks(range(len(ys)), ys)
    axis.set_xlabel(x)
    axis.set_ylabel(y)
    for (i, j), figure in np.ndenumerate(grid):
        light = np.isfinite(figure) and image.norm(figure) > 0.6
        axis.text(j, i, 'failed' if np.isnan(figure) else f'{figure:.3g}', ha='center',
                  va='center', color='black' if light else 'white', fontsize=8)
    others = [c for c in campaign.columns if c not in (x, y)]
    axis.set_title(f'{campaign.plant}: {value}' + (f' (worst over {", ".join(others)})'
                                                   if others else ''))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _write_about(campaign: Campaign, out: Path, extra: dict) -> None:
    versions = {name: _version(name) for name in ('dftc_ros', 'numpy', 'rotorpy', 'dask',
                                                  'distributed')}
    about = {'spec': _plain(campaign.spec), 'versions': versions} | extra
    (out / ABOUT).write_text(json.dumps(about, indent=2) + '\n')


def _version(name: str) -> str | None:
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def cluster_of(client) -> dict:
    """Return the scheduler's address and its workers (threads each), for campaign.json."""
    info = client.scheduler_info()
    workers = info.get('workers', {})
    return {'scheduler': info.get('address'), 'workers': len(workers),
            'threads': sorted(w.get('nthreads', 0) for w in workers.values()),
            'local': client.cluster is not None}


@contextmanager
def connect(workers: int | None = None, scheduler: str | None = None):
    """
    Yield a ``distributed.Client`` of ``scheduler``, or of a LocalCluster started here.

    The LocalCluster has ``workers`` worker processes (default: one per usable core), one
    thread each; it is shut down on exit.
    """
    with extra('distributed'):
        from distributed import Client, LocalCluster
    if scheduler:
        try:
            client = Client(scheduler, timeout='10s')
        except (OSError, TimeoutError) as error:
            raise RunFailedError(f'cannot reach the scheduler {scheduler}: {error}') from None
        try:
            yield client
        finally:
            client.close()
        return
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    with LocalCluster(n_workers=workers or cores or 1, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client


class ProgressBar:
    """Flights done / total, failures and an ETA on one line of ``stream``."""

    def __init__(self, stream, before: int, total: int):
        self.stream, self.before, self.total = stream, before, total

    def __call__(self, count: int, missing: int, failed: int, seconds: float) -> None:
        done = self.before + count
        width = 30
        bar = '#' * (width * done // max(self.total, 1))
        eta = seconds / count * (missing - count)
        self.stream.write(f'\r[{bar:<{width}}] {done}/{self.total} flights, {failed} failed, '
                          f'ETA {int(eta) // 60}:{int(eta) % 60:02d} ')
        if count == missing:
            self.stream.write('\n')
        self.stream.flush()


def parser() -> argparse.ArgumentParser:
    """Build the command line of dftc_campaign."""
    ap = argparse.ArgumentParser(
        prog='dftc_campaign', description=__doc__.lstrip().split('\n\n')[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='\n'.join(__doc__.lstrip().split('\n')[2:]))
    ap.add_argument('spec', metavar='SPEC.yaml', help='the campaign (see above)')
    ap.add_argument('--out', required=True, metavar='DIR', help='output folder (and journal)')
    where = ap.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, metavar='N',
                       help='worker processes of the local cluster (default: one per core)')
    where.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                       help='use the cluster of this running dask scheduler')
    ap.add_argument('--quiet', action='store_true', help='no progress bar, no summary line')
    return ap


def main(argv=None) -> int:
    """Entry point of ``dftc_campaign``; returns the exit code."""
    args = parser().parse_args(argv)
    out = Path(args.out)
    try:
        if args.workers is not None and args.workers < 1:
            raise UsageError(f'--workers must be at least 1, got {args.workers}')
        campaign = plan(load_spec(args.spec))
        before = len([f for f in campaign.flights if f.key in check_out(campaign, out)])
        show = not args.quiet and sys.stderr.isatty() and not os.environ.get('CI')
        progress = ProgressBar(sys.stderr, before, len(campaign.flights)) if show else None
        with connect(args.workers, args.scheduler) as client:
            stats = run_campaign(campaign, out, client, progress)
        if not args.quiet:
            print(f'wrote {out / RESULTS}: {stats["flights"]} flights, {stats["flown"]} flown '
                  f'now, {stats["failed"]} failed, {stats["wall_seconds"]:.1f} s')
    except RunFailedError as error:
        print(f'dftc_campaign: error: {error}', file=sys.stderr)
        return 1
    except DftcError as error:
        print(f'dftc_campaign: error: {error}', file=sys.stderr)
        return 2
    except OSError as error:  # --out is a file, or a folder we may not write
        print(f'dftc_campaign: error: {error.strerror}: {error.filename or out}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print('dftc_campaign: interrupted; run it again to fly the missing flights',
              file=sys.stderr)
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())
