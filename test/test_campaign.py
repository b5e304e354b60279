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
dftc_campaign: flights equal to their direct runs, nothing lost, nothing flown twice.

In-process tests use a LocalCluster of threads; the last two start a real ``dask scheduler``
and two ``dask worker`` processes on 127.0.0.1 and kill a worker, then the client.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys

from conftest import REPO, wait_until
from dftc_ros.config import scenario_of
from dftc_ros.core.flight import fly_stream, Stream
from dftc_ros.core.simulate import run_scenario
from dftc_ros.sim import campaign, UsageError
from dftc_ros.sim.campaign import plan, run_campaign
from dftc_ros.sim.cases import case_params
from dftc_ros.sim.cli import main as dftc_sim
from distributed import Client, LocalCluster
import numpy as np
import pytest
import yaml

SPEC = {'plant': 'lgvi', 'params_file': 'paper_dt0p05.yaml', 't_final': 0.5,
        'grid': {'fts_controller.dt': [0.05, 0.1], 'fts_controller.p': [1.2, 1.3]}}
BIN = Path(sys.executable).parent


@pytest.fixture(scope='module')
def client():
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


def rows(out: Path) -> list[dict]:
    with open(out / 'results.csv', newline='') as stream:
        return list(csv.DictReader(stream))


def write_spec(path: Path, spec: dict) -> str:
    path.write_text(yaml.safe_dump(spec))
    return str(path)


def test_each_row_is_the_direct_run_bit_for_bit(tmp_path, client):
    stats = run_campaign(plan(SPEC), tmp_path, client)
    assert stats['flights'] == stats['flown'] == 4 and stats['failed'] == 0
    table = rows(tmp_path)
    assert [(r['fts_controller.dt'], r['fts_controller.p']) for r in table] == [
        ('0.05', '1.2'), ('0.05', '1.3'), ('0.1', '1.2'), ('0.1', '1.3')]   # the grid's order
    for row in table:
        dt, p = float(row['fts_controller.dt']), float(row['fts_controller.p'])
        run = run_scenario(scenario_of(case_params('paper_dt0p05.yaml', dt=dt, t_final=0.5,
                                                   p=p)))
        summary = run.summary()
        assert float(row['dv_max']) == summary['dV_max']
        assert float(row['final_error']) == summary['final_position_error']
        assert float(row['max_thrust']) == summary['max_thrust']
        error = np.linalg.norm(run.position_error[run.t >= 0.25 - 1e-9], axis=1)
        np.testing.assert_allclose(float(row['max_error']), error.max(), rtol=1e-15)
        np.testing.assert_allclose(float(row['rms_error']), np.sqrt(np.mean(error ** 2)),
                                   rtol=1e-14)
        force = run.force                   # gravity +z (NED): vertical is -z
        tilt = np.degrees(np.arccos(-force[:, 2] / np.linalg.norm(force, axis=1)))
        np.testing.assert_allclose(float(row['max_tilt']), tilt.max(), rtol=1e-12)
        assert row['diverged'] == row['failed'] == 'False' and len(row['key']) == 16
        assert math.isnan(float(row['max_vehicle_tilt']))   # a point mass has no attitude


def test_a_row_is_dftc_sim_offline_of_its_settings(tmp_path, client):
    run_campaign(plan(SPEC | {'grid': {'fts_controller.dt': [0.1]}}), tmp_path / 'c', client)
    assert dftc_sim(['--offline', '--params-file', 'paper_dt0p05.yaml', '--dt', '0.1',
                     '--t-final', '0.5', '--out', str(tmp_path / 's'), '--no-plots',
                     '--quiet']) == 0
    summary = json.loads((tmp_path / 's' / 'summary.json').read_text())
    row, = rows(tmp_path / 'c')
    assert (float(row['dv_max']), float(row['final_error']), float(row['max_thrust'])) == (
        summary['dV_max'], summary['final_position_error'], summary['max_thrust'])


def test_odometry_latency_is_an_axis_flown_through_the_controllers_loop(tmp_path, client):
    # issue 17: a latency axis. stream.* keys are core.flight.Stream's; a flight with a stream
    # is fly_stream's (the node's loop through the stream model), one without is unchanged
    # (its key too: the journals of campaigns without a stream hold)
    spec = {'plant': 'lgvi', 'params_file': 'paper_dt0p01.yaml', 't_final': 4.0,
            'grid': {'stream.latency': [0.0, 0.05],
                     'fts_controller.sampling': ['timer', 'odometry']}}
    campaign = plan(spec)
    plain = plan(spec | {'grid': {'fts_controller.sampling': ['timer', 'odometry']}})
    assert [f.key for f in campaign.flights[:2]] == [f.key for f in plain.flights]
    run_campaign(campaign, tmp_path, client)
    table = {(r['stream.latency'], r['fts_controller.sampling']): r for r in rows(tmp_path)}
    params = case_params('paper_dt0p01.yaml', t_final=4.0)
    controller = params['fts_controller'].changed({'sampling': 'timer'}, running=False)
    direct = fly_stream(controller, params['lgvi_plant'], params['trajectory_publisher'],
                        Stream(latency=0.05)).run('discrete', 0.01, 4.0)
    assert float(table[('0.05', 'timer')]['final_error']) == \
        direct.summary()['final_position_error']
    # rolled forward, late odometry costs millimetres; used as if current, far more
    late = {s: float(table[('0.05', s)]['rms_error']) for s in ('timer', 'odometry')}
    assert late['odometry'] > 2 * late['timer'], late
    with pytest.raises(UsageError, match='stream.latency = -0.1: must be a number of seconds'):
        plan(spec | {'grid': {'stream.latency': [-0.1]}})
    with pytest.raises(UsageError, match="'stream.delay': the stream model has"):
        plan(spec | {'grid': {'stream.delay': [0.1]}})


def test_a_flight_that_raises_is_a_row_with_its_reason(tmp_path, client, monkeypatch):
    def fails_at_p13(scenario, record=True):
        if scenario.controller.p == 1.3:
            raise RuntimeError('a flight that raises')
        return run_scenario(scenario, record)
    monkeypatch.setattr(campaign, 'run_scenario', fails_at_p13)
    stats = run_campaign(plan(SPEC), tmp_path, client)
    assert stats['failed'] == 2
    table = rows(tmp_path)
    assert [r['failed'] for r in table] == ['False', 'True', 'False', 'True']
    assert table[1]['reason'] == 'RuntimeError: a flight that raises'
    assert table[1]['max_error'] == 'nan' and table[0]['max_error'] != 'nan'


def test_a_restart_flies_only_the_missing_flights(tmp_path, client, monkeypatch):
    run_campaign(plan(SPEC), tmp_path, client)
    first = (tmp_path / 'results.csv').read_bytes()
    journal = tmp_path / 'journal.jsonl'
    lines = journal.read_text().splitlines()
    journal.write_text('\n'.join(lines[:2]) + '\n' + lines[2][:30])  # a torn last line
    flown = []

    def counted(scenario, record=True):
        flown.append(scenario.controller.p)
        return run_scenario(scenario, record)
    monkeypatch.setattr(campaign, 'run_scenario', counted)
    stats = run_campaign(plan(SPEC), tmp_path, client)
    assert stats['flown'] == len(flown) == 2
    assert (tmp_path / 'results.csv').read_bytes() == first
    assert run_campaign(plan(SPEC), tmp_path, client)['flown'] == 0 and len(flown) == 2


def test_another_spec_in_the_same_out_is_refused(tmp_path, client, capsys):
    run_campaign(plan(SPEC), tmp_path / 'out', client)
    other = SPEC | {'grid': SPEC['grid'] | {'fts_controller.p': [1.2, 1.4]}}
    code = campaign.main([write_spec(tmp_path / 'other.yaml', other), '--out',
                          str(tmp_path / 'out'), '--quiet'])
    err = capsys.readouterr().err
    assert code == 2 and err.count('\n') == 1
    assert 'grid.fts_controller.p differs' in err


def test_one_and_two_workers_write_the_same_results(tmp_path, client):
    spec = SPEC | {'grid': SPEC['grid'] | {'fts_controller.p': [1.1, 1.2, 1.3, 1.5]}}
    run_campaign(plan(spec), tmp_path / 'one', client)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as two:
        stats = run_campaign(plan(spec), tmp_path / 'two', two)
    assert json.loads((tmp_path / 'two' / 'campaign.json').read_text())['cluster'][
        'workers'] == 2 and stats['flown'] == 8
    assert (tmp_path / 'one' / 'results.csv').read_bytes() == (
        tmp_path / 'two' / 'results.csv').read_bytes()


@pytest.mark.parametrize('change, message', [
    ({'gird': {}}, "unknown key 'gird'"),
    ({'plant': 'point_mass'}, 'plant must be one of lgvi, rotorpy'),
    ({'grid': {'fts_controller.q': [1]}}, "unknown parameter 'q'"),
    ({'grid': {'rotorpy_plant.vehicle': ['crazyflie']}}, "'rotorpy_plant.vehicle' is not"),
    ({'grid': {'fts_controller.p': [1.2, 2.5]}}, "'p' = 2.5 is outside (1, 2)"),
    ({'grid': {'fts_controller.p': []}}, 'non-empty list'),
    ({'grid': {'fts_controller.p': [1.2, 1.2]}}, 'the same settings'),
    ({'t_final': -1}, 't_final must be a number of seconds > 0'),
    ({'t_final': 0.01}, 'less than one step'),
    ({'params_file': 'missing.yaml'}, 'does not exist'),
    ({'plot': {'value': 'max_error', 'x': 'fts_controller.dt', 'y': 'p'}}, 'two different'),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, change, message):
    code = campaign.main([write_spec(tmp_path / 'spec.yaml', SPEC | change), '--out',
                          str(tmp_path / 'out')])
    captured = capsys.readouterr()
    assert code == 2 and captured.err.count('\n') == 1 and 'Traceback' not in captured.err
    assert message in captured.err
    assert not (tmp_path / 'out').exists()


def test_the_readme_example_runs(tmp_path, client):
    spec = yaml.safe_load((Path(REPO) / 'docs' / 'campaign_example.yaml').read_text())
    stats = run_campaign(plan(spec | {'t_final': 0.1}), tmp_path, client)
    assert stats['flights'] == 12 and stats['failed'] == 0
    assert {r['case'] for r in rows(tmp_path)} == {'offset_1m', 'offset_2m_moving'}
    assert (tmp_path / 'heatmap.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_a_rotorpy_row_is_dftc_sim_offline_and_a_vehicle_brings_its_mass(tmp_path, client):
    spec = {'plant': 'rotorpy', 'params_file': 'rotorpy_helix.yaml', 't_final': 0.1,
            'grid': {'fts_controller.p': [1.2, 1.3]}}
    run_campaign(plan(spec), tmp_path / 'c', client)
    assert dftc_sim(['--offline', '--plant', 'rotorpy', '--t-final', '0.1', '--out',
                     str(tmp_path / 's'), '--no-plots', '--quiet']) == 0
    summary = json.loads((tmp_path / 's' / 'summary.json').read_text())
    row = rows(tmp_path / 'c')[0]
    assert (float(row['dv_max']), float(row['max_thrust'])) == (summary['dV_max'],
                                                                summary['max_thrust'])
    vehicles = plan(spec | {'grid': {'rotorpy_plant.vehicle': ['hummingbird', 'crazyflie']}})
    assert [f.params['fts_controller']['mass'] for f in vehicles.flights] == [0.5, 0.03]
    # and nothing else: the limit stays the spec's (it was set to the rotors' 50.13 N, ten
    # times the hummingbird's weight, so the envelope was flown with a looser limit than a
    # user's default 2 x the weight)
    assert {f.params['fts_controller']['max_thrust'] for f in vehicles.flights} == {0.0}
    # the vehicle's own tilt beside the one asked for (issue 17): it lags the command
    asked, tilted = float(row['max_tilt']), float(row['max_vehicle_tilt'])
    assert 0.0 < tilted < asked <= 45.0 + 1e-9


def test_the_progress_bar_says_done_total_failures_and_eta():
    stream = io.StringIO()
    bar = campaign.ProgressBar(stream, before=2, total=6)
    bar(1, 4, 1, 10.0)
    assert stream.getvalue() == f'\r[{"#" * 15:<30}] 3/6 flights, 1 failed, ETA 0:30 '
    bar(4, 4, 1, 40.0)
    assert stream.getvalue().endswith('6/6 flights, 1 failed, ETA 0:00 \n')


def test_the_command_on_its_own_local_cluster_is_quiet_off_a_terminal(tmp_path, capsys,
                                                                      monkeypatch):
    monkeypatch.delenv('CI', raising=False)
    spec = SPEC | {'grid': {'fts_controller.dt': [0.1]}}
    assert campaign.main([write_spec(tmp_path / 'spec.yaml', spec), '--out',
                          str(tmp_path / 'out'), '--workers', '1']) == 0
    captured = capsys.readouterr()
    assert captured.err == '' and captured.out.startswith(f'wrote {tmp_path / "out"}')
    about = json.loads((tmp_path / 'out' / 'campaign.json').read_text())
    assert about['cluster']['local'] and about['cluster']['threads'] == [1]
    assert set(about['versions']) == {'dftc_ros', 'numpy', 'rotorpy', 'dask', 'distributed'}


def test_without_dask_the_command_says_in_one_line_how_to_get_it(tmp_path):
    (tmp_path / 'sitecustomize.py').write_text(
        'import sys\n'
        'class Hide:\n'
        '    def find_spec(self, name, path=None, target=None):\n'
        "        if name.split('.')[0] in ('dask', 'distributed'):\n"
        "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
        'sys.meta_path.insert(0, Hide())\n')
    done = subprocess.run(
        [shutil.which('dftc_campaign'), write_spec(tmp_path / 'spec.yaml', SPEC), '--out',
         str(tmp_path / 'out')], env=dict(os.environ, PYTHONPATH=str(tmp_path)),
        capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr == (
        'dftc_campaign: error: distributed is not installed: pip install '
        'dask[distributed]==2026.11.0\n')


# --- real processes: a dask scheduler and two workers on 127.0.0.1 ---------------------------

LONG = {'plant': 'lgvi', 'params_file': 'paper_dt0p01.yaml', 't_final': 3.0,
        'grid': {'fts_controller.p': [round(1.05 + 0.05 * i, 2) for i in range(16)]}}


def _start(args, **kwargs):
    env = dict(os.environ, CI='true')
    return subprocess.Popen(args, cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, **kwargs)


def _stop(processes):
    for process in processes:
        if process.poll() is None:
            process.kill()
    for process in processes:
        process.wait(timeout=10)


@pytest.fixture(scope='module')
def scheduler(tmp_path_factory):
    file = tmp_path_factory.mktemp('dask') / 'scheduler.json'
    process = _start([str(BIN / 'dask'), 'scheduler', '--host', '127.0.0.1', '--port', '0',
                      '--no-dashboard', '--scheduler-file', str(file)])
    try:
        wait_until(lambda: file.exists() and file.stat().st_size, 30, 'the scheduler file')
        yield json.loads(file.read_text())['address']
    finally:
        _stop([process])


@pytest.fixture
def workers(scheduler):
    processes = [_start([str(BIN / 'dask'), 'worker', scheduler, '--nthreads', '1',
                         '--no-nanny', '--no-dashboard']) for _ in range(2)]
    try:
        with Client(scheduler) as client:
            client.wait_for_workers(2, timeout=60)
        yield processes
    finally:
        _stop(processes)


def _journal(out: Path) -> list[str]:
    path = out / 'journal.jsonl'
    keys = []
    for line in path.read_text().splitlines() if path.exists() else ():
        try:
            keys.append(json.loads(line)['key'])
        except json.JSONDecodeError:
            pass
    return keys


def _campaign(spec_file, out, scheduler):
    return _start([shutil.which('dftc_campaign'), spec_file, '--out', str(out), '--scheduler',
                   scheduler])


def test_a_worker_killed_mid_campaign_loses_no_flight(tmp_path, scheduler, workers):
    out = tmp_path / 'out'
    client = _campaign(write_spec(tmp_path / 'spec.yaml', LONG), out, scheduler)
    try:
        wait_until(lambda: len(_journal(out)) >= 3, 60, 'three flights in the journal')
        workers[0].send_signal(signal.SIGKILL)
        assert client.wait(timeout=60) == 0
    finally:
        _stop([client])
    keys = _journal(out)
    assert len(keys) == len(set(keys)) == 16       # each flight once in the journal
    table = rows(out)
    assert sorted(r['key'] for r in table) == sorted(keys) and len(table) == 16
    assert not any(r['failed'] == 'True' for r in table)
    about = json.loads((out / 'campaign.json').read_text())
    assert about['cluster']['workers'] == 1, 'the worker was not killed before the end'


def test_a_killed_client_resumes_with_the_missing_flights_only(tmp_path, scheduler, workers):
    out, spec_file = tmp_path / 'out', write_spec(tmp_path / 'spec.yaml', LONG)
    client = _campaign(spec_file, out, scheduler)
    try:
        wait_until(lambda: len(_journal(out)) >= 3, 60, 'three flights in the journal')
        client.send_signal(signal.SIGKILL)
        client.wait(timeout=10)
    finally:
        _stop([client])
    before = set(_journal(out))
    assert 3 <= len(before) < 16, 'the client finished before it was killed'
    again = _campaign(spec_file, out, scheduler)
    try:
        assert again.wait(timeout=60) == 0
    finally:
        _stop([again])
    about = json.loads((out / 'campaign.json').read_text())
    assert about['flown'] == 16 - len(before) and about['cluster']['scheduler'] == scheduler
    keys = _journal(out)
    assert len(keys) == len(set(keys)) == 16 and not math.isnan(float(rows(out)[0]['rms_error']))


def test_monte_carlo_in_chunks_on_the_cluster_equals_the_one_process_run(
        tmp_path, scheduler, workers):
    # issue 17: dftc_monte_carlo on the same cluster, its vehicles in chunks; vehicle i of a
    # batch is its one-vehicle run, so the chunks joined are the one-process run bit for bit
    args = ['--vehicles', '90', '--dt', '0.05', '0.1', '--t-final', '3', '--csv', '--quiet']
    one = subprocess.run([shutil.which('dftc_monte_carlo'), *args, '--out', str(tmp_path / 'one')],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    many = subprocess.run([shutil.which('dftc_monte_carlo'), *args, '--out',
                           str(tmp_path / 'many'), '--scheduler', scheduler, '--chunk', '20'],
                          cwd=REPO, capture_output=True, text=True, timeout=120)
    assert one.returncode == many.returncode == 0, one.stderr + many.stderr
    assert (tmp_path / 'one' / 'vehicles.csv').read_bytes() == (
        tmp_path / 'many' / 'vehicles.csv').read_bytes()
    groups = [json.loads((tmp_path / name / 'monte_carlo.json').read_text())['groups']
              for name in ('one', 'many')]
    for group in groups[0] + groups[1]:
        del group['seconds'], group['vehicle_steps_per_second']   # wall times
    assert groups[0] == groups[1] and len(groups[0]) == 4
