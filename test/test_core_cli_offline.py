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

"""``dftc_sim --offline``: the files of Table I and of one run, and the one-line errors."""

import csv
import json
import math

from dftc_ros.core.simulate import metrics_of
from dftc_ros.sim.cli import main
import numpy as np
import pytest

TABLE1_KEYS = {'scheme', 'dt', 't_final', 'dV_max', 'final_position_error', 'max_thrust'}
SUMMARY_KEYS = ['scheme', 'dt', 't_final', 'dV_max', 'final_position_error', 'max_thrust',
                'settling_time', 'settling_tolerance', 'samples', 'diverged', 'reason', 'mode']
CSV_COLUMNS = ['t', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'xd', 'yd', 'zd', 'fx', 'fy', 'fz', 'V',
               'ex', 'ey', 'ez', 'evx', 'evy', 'evz', 'thrust', 'V_position']
PAPER = {(0.01, 5.0), (0.05, 10.0), (0.1, 30.0)}


@pytest.fixture(scope='module')
def table1(tmp_path_factory):
    out = tmp_path_factory.mktemp('table1')
    code = main(['--offline', '--table1', '--out', str(out), '--no-plots', '--quiet'])
    return code, out


def read_csv(path):
    with open(path, newline='') as handle:
        rows = list(csv.reader(handle))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    return header, {name: body[:, i] for i, name in enumerate(header)}


def test_table1_exits_zero_and_writes_its_files(table1):
    code, out = table1
    assert code == 0
    assert (out / 'table1.json').is_file() and (out / 'table1.md').is_file()


def test_table1_json_has_the_six_rows(table1):
    rows = json.loads((table1[1] / 'table1.json').read_text())
    assert isinstance(rows, list) and len(rows) == 6
    for row in rows:
        assert TABLE1_KEYS <= set(row)
    cases = {(row['scheme'], row['dt'], row['t_final']) for row in rows}
    assert cases == {(s, dt, tf) for s in ('discrete', 'continuous') for dt, tf in PAPER}
    for row in rows:
        if row['scheme'] == 'discrete':
            assert row['dV_max'] <= 1e-20 and row['final_position_error'] <= 1e-9
        else:
            assert row['dV_max'] > 1e-7
    md = (table1[1] / 'table1.md').read_text().strip().splitlines()
    assert len(md) == 2 + 6 and md[0].startswith('|')


def summaries(out):
    found = {}
    for path in sorted(out.glob('*/summary.json')):
        summary = json.loads(path.read_text())
        found[(summary['scheme'], summary['dt'])] = (summary, path.parent)
    return found


def test_every_run_has_a_summary_with_settling_time(table1):
    found = summaries(table1[1])
    assert len(found) == 6
    rows = {(r['scheme'], r['dt']): r for r in json.loads((table1[1] / 'table1.json').read_text())}
    for key, (summary, _) in found.items():
        assert list(summary) == SUMMARY_KEYS
        assert summary['mode'] == 'offline' and summary['samples'] == round(key[1] ** -1 * {
            0.01: 5.0, 0.05: 10.0, 0.1: 30.0}[key[1]]) + 1
        for name in TABLE1_KEYS:
            assert summary[name] == rows[key][name]
        if key[0] == 'discrete':
            assert 0.0 < summary['settling_time'] < summary['t_final']


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
@pytest.mark.parametrize('dt, t_final', sorted(PAPER))
def test_run_csv_has_one_row_per_sample(table1, scheme, dt, t_final):
    summary, folder = summaries(table1[1])[(scheme, dt)]
    header, columns = read_csv(folder / 'run.csv')
    assert header == CSV_COLUMNS
    n = int(round(t_final / dt))
    assert columns['t'].size == n + 1
    np.testing.assert_allclose(columns['t'], np.arange(n + 1) * dt, rtol=0, atol=1e-12)
    # The file holds the run itself, to the last bit (%.17g): the summary follows from it.
    error, force = (np.column_stack([columns[a + c] for c in 'xyz']) for a in ('e', 'f'))
    metrics, settling = metrics_of(columns['t'], columns['V'], error, force)
    assert float(metrics.dv_max) == summary['dV_max']
    settled = None if np.isnan(settling) else float(settling)
    assert settled == summary['settling_time']
    np.testing.assert_array_equal(columns['thrust'], np.linalg.norm(force, axis=1))
    error = np.array([columns[a][-1] - columns[a + 'd'][-1] for a in 'xyz'])
    assert math.isclose(np.linalg.norm(error), summary['final_position_error'],
                        rel_tol=1e-12, abs_tol=1e-15)
    thrust = np.linalg.norm(np.column_stack([columns['fx'], columns['fy'], columns['fz']]),
                            axis=1)
    assert thrust.max() == pytest.approx(summary['max_thrust'], rel=1e-15)


def test_one_scenario_with_overrides(tmp_path, capsys):
    code = main(['--offline', '--params-file', 'paper_dt0p05.yaml', '--scheme', 'continuous',
                 '--dt', '0.02', '--t-final', '2', '--out', str(tmp_path), '--no-plots',
                 '--quiet'])
    assert code == 0
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert (summary['scheme'], summary['dt'], summary['t_final']) == ('continuous', 0.02, 2.0)
    _, columns = read_csv(tmp_path / 'run.csv')
    assert columns['t'].size == 101
    assert capsys.readouterr().out == ''


def assert_one_line_error(capsys, *fragments):
    err = capsys.readouterr().err
    assert 'Traceback' not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith('dftc_sim: error: ')
    for fragment in fragments:
        assert fragment in lines[0]


def test_missing_params_file_exits_2_in_one_line(tmp_path, capsys):
    missing = tmp_path / 'missing.yaml'
    code = main(['--offline', '--params-file', str(missing), '--out', str(tmp_path / 'o'),
                 '--no-plots'])
    assert code == 2
    assert_one_line_error(capsys, 'missing.yaml', 'does not exist')


@pytest.mark.parametrize('text, fragment', [
    ('fts_controller:\n  ros__parameters:\n    beta: -1.0\n', "'beta' = -1"),
    ('fts_controller:\n  ros__parameters:\n    betta: 0.01\n', "unknown parameter 'betta'"),
    ('fts_controler:\n  ros__parameters:\n    beta: 0.01\n', "unknown node 'fts_controler'"),
    ('fts_controller:\n  ros__parameters:\n    P: [1.0, -2.0, 1.0]\n', 'positive definite'),
    ('fts_controller: [unclosed\n', 'not valid YAML'),
    ('fts_controller:\n  ros__parameters: [1, 2]\n', 'must map names to values'),
    ('1:\n  ros__parameters:\n    beta: 0.01\n', 'node name 1 is not a string'),
])
def test_bad_params_file_exits_2_in_one_line(tmp_path, capsys, text, fragment):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    code = main(['--offline', '--params-file', str(path), '--out', str(tmp_path / 'o'),
                 '--no-plots'])
    assert code == 2
    assert_one_line_error(capsys, fragment)
    assert not (tmp_path / 'o' / 'summary.json').exists()


def test_unreadable_params_file_exits_2_in_one_line(tmp_path, capsys):
    folder = tmp_path / 'a_folder.yaml'
    folder.mkdir()
    code = main(['--offline', '--params-file', str(folder), '--out', str(tmp_path / 'o'),
                 '--no-plots'])
    assert code == 2
    assert_one_line_error(capsys, 'a_folder.yaml', 'cannot be read')
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(b'\xff\xfe\x00 not text')
    assert main(['--offline', '--params-file', str(binary), '--out', str(tmp_path / 'o'),
                 '--no-plots']) == 2
    assert_one_line_error(capsys, 'binary.yaml', 'not UTF-8')


def test_table1_refuses_a_params_file(tmp_path, capsys):
    code = main(['--offline', '--table1', '--params-file', 'paper_dt0p05.yaml', '--out',
                 str(tmp_path), '--no-plots'])
    assert code == 2
    assert_one_line_error(capsys, '--table1')


def test_out_that_is_a_file_is_a_one_line_error(tmp_path, capsys):
    from dftc_ros.sim.cli import main
    blocker = tmp_path / 'taken'
    blocker.write_text('not a folder')
    assert main(['--offline', '--out', str(blocker / 'sub'), '--no-plots', '--quiet']) == 2
    err = capsys.readouterr().err
    assert err.startswith('dftc_sim: error: ') and 'Traceback' not in err
    assert str(blocker) in err


def test_one_run_writes_its_plot_and_prints_its_summary(tmp_path, capsys):
    code = main(['--offline', '--params-file', 'paper_dt0p1.yaml', '--t-final', '3',
                 '--out', str(tmp_path)])
    assert code == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads((tmp_path / 'summary.json').read_text())
    assert list(printed) == SUMMARY_KEYS and printed['samples'] == 31
    assert (tmp_path / 'errors_thrust.png').stat().st_size > 10_000


def test_sweep_writes_both_schemes_at_every_step(tmp_path):
    from dftc_ros.sim.cases import SWEEP_STEPS
    assert main(['--offline', '--sweep', '--t-final', '1', '--out', str(tmp_path),
                 '--quiet']) == 0
    sweep = json.loads((tmp_path / 'sweep.json').read_text())
    assert set(sweep) == {'discrete', 'continuous'}
    for rows in sweep.values():
        assert [row['dt'] for row in rows] == list(SWEEP_STEPS)
        assert all(row['t_final'] == 1.0 for row in rows)
    assert (tmp_path / 'dv_max_vs_dt.png').stat().st_size > 10_000


@pytest.mark.parametrize('args, fragments', [
    (['--dt', '10', '--t-final', '5'], ('t_final = 5 s', 'less than one step', 'dt = 10 s')),
    (['--t-final', '0'], ('t_final > 0',)),
    (['--timeout', 'nan'], ('--timeout', 'nan')),
    (['--timeout', '-1'], ('--timeout',)),
    (['--dt', '0'], ("'dt'",)),
])
def test_bad_command_line_values_exit_2_in_one_line(tmp_path, capsys, args, fragments):
    code = main(['--offline', *args, '--out', str(tmp_path / 'o'), '--no-plots'])
    assert code == 2
    assert_one_line_error(capsys, *fragments)
    assert not (tmp_path / 'o').exists()


def test_nodes_that_disagree_on_dt_exit_2_in_one_line(tmp_path, capsys):
    path = tmp_path / 'mismatch.yaml'
    path.write_text('lgvi_plant:\n  ros__parameters:\n    dt: 0.01\n'
                    'fts_controller:\n  ros__parameters:\n    dt: 0.02\n')
    code = main(['--offline', '--params-file', str(path), '--out', str(tmp_path / 'o'),
                 '--no-plots'])
    assert code == 2
    assert_one_line_error(capsys, 'disagree on dt', 'lgvi_plant 0.01 s', 'fts_controller 0.02 s')
    assert not (tmp_path / 'o').exists()


def test_a_diverging_run_exits_1_and_still_writes_its_files(tmp_path, capsys):
    # a start 9e5 m/s fast leaves the 1e6 envelope within a few steps
    path = tmp_path / 'fast.yaml'
    path.write_text('lgvi_plant:\n  ros__parameters:\n    initial_velocity: [0.0, 0.0, 900000.0]\n'
                    '    dt: 0.1\n    t_final: 5.0\n'
                    'fts_controller:\n  ros__parameters:\n    dt: 0.1\n    thrust_to_weight: 0.0\n'
                    'trajectory_publisher:\n  ros__parameters:\n    dt: 0.1\n')
    code = main(['--offline', '--params-file', str(path), '--out', str(tmp_path / 'o'),
                 '--no-plots', '--quiet'])
    assert code == 1
    summary = json.loads((tmp_path / 'o' / 'summary.json').read_text())
    assert summary['diverged'] is True and 'left the envelope' in summary['reason']
    _, columns = read_csv(tmp_path / 'o' / 'run.csv')
    assert columns['t'].size == summary['samples'] < 51


def test_the_offline_path_imports_no_rclpy(tmp_path):
    import subprocess
    import sys
    code = ('import sys; from dftc_ros.sim.cli import main; '
            f'assert main(["--offline", "--t-final", "0.5", "--out", {str(tmp_path)!r}, '
            '"--quiet"]) == 0; '
            'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosbags") '
            'or m.startswith("dftc_ros.ros") or m == "dftc_ros.sim.orchestrate"]; '
            'assert not bad, bad')
    result = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
