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
dftc_sim cannot mix or lose runs: isolation, killed runs, data loss, bad configurations.

The runs are real ``dftc_sim`` processes with their three node processes over DDS, except
where the fault is a failing disk write, which is injected into the recorder of an
in-process run.
"""

import errno
import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from conftest import CONFIG, stacks, wait_until
from dftc_ros.config import load_params, scenario_of, with_overrides
from dftc_ros.core.simulate import run_scenario
from dftc_ros.sim.cli import main
from dftc_ros.sim.orchestrate import DEAF_AFTER
import numpy as np
import pytest
from test_ros_faults import alive, command_name

pytestmark = pytest.mark.ros

NODE_NAMES = ('lgvi_plant', 'fts_controller', 'trajectory_publisher')


def sim(out, *args, config='paper_dt0p01.yaml', t_final='60'):
    """Start a dftc_sim process on ``config`` (from config/), writing into ``out``."""
    return subprocess.Popen(
        [sys.executable, '-m', 'dftc_ros.sim.cli', '--params-file', os.path.join(CONFIG, config),
         '--t-final', t_final, '--out', str(out), '--no-plots', *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def node_pids(process):
    """{node name: pid} of the node processes ``process`` has started so far."""
    pids = {}
    try:
        tasks = list(Path(f'/proc/{process.pid}/task').iterdir())
    except OSError:
        return pids
    for task in tasks:
        try:
            children = [int(c) for c in (task / 'children').read_text().split()]
        except OSError:
            continue  # a thread that ended meanwhile
        for pid in children:
            for part in command_name(pid):
                pids.update({name: pid for name in NODE_NAMES if part.endswith(name.encode())})
    return pids


def running(process, out, what='the loop to run'):
    """Wait until the three nodes are up and the bag holds a flushed second of the loop."""
    pids = wait_until(lambda: process.poll() is not None
                      or (len(node_pids(process)) == 3 and node_pids(process)), 30,
                      'the three node processes')
    assert process.poll() is None, process.communicate()[1]
    mcap = out / 'bag' / 'bag.mcap'
    wait_until(lambda: process.poll() is not None
               or (mcap.exists() and mcap.stat().st_size > 200_000), 30, what)
    assert process.poll() is None, process.communicate()[1]
    return pids


def finish(process, timeout=60):
    try:
        _, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        where = stacks(process.pid)      # before the kill (finally): where it hung
        pytest.fail(f'dftc_sim did not end within {timeout} s; its threads then:\n{where}')
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return err


def error_line(err):
    """Return the one ``dftc_sim: error:`` line of stderr (progress lines aside)."""
    assert 'Traceback' not in err, err
    lines = [line for line in err.splitlines() if line.startswith('dftc_sim: error:')]
    assert len(lines) == 1, err
    return lines[0]


def read_csv(path):
    data = np.loadtxt(path, delimiter=',', skiprows=1)
    header = Path(path).read_text().splitlines()[0].split(',')
    return {name: data[:, i] for i, name in enumerate(header)}


# ---- 12. Isolation ---------------------------------------------------------------------------

def test_two_runs_started_together_each_report_their_own_numbers(tmp_path, fault_matrix):
    # Before: both on the session's ROS_DOMAIN_ID, each loop answered by the other's nodes too.
    started = time.monotonic()
    runs = {scheme: sim(tmp_path / scheme, '--scheme', scheme,
                        config='paper_dt0p05.yaml', t_final='10')
            for scheme in ('discrete', 'continuous')}
    errs = {scheme: finish(process, 120) for scheme, process in runs.items()}
    elapsed = time.monotonic() - started
    domains = {}
    for scheme, process in runs.items():
        assert process.returncode == 0, errs[scheme]
        domains[scheme] = int(re.search(r'ROS_DOMAIN_ID=(\d+)', errs[scheme]).group(1))
        params = with_overrides(load_params(os.path.join(CONFIG, 'paper_dt0p05.yaml')),
                                {'scheme': scheme, 't_final': 10.0})
        offline = run_scenario(scenario_of(params))
        columns = read_csv(tmp_path / scheme / 'run.csv')
        assert columns['t'].size == 201
        np.testing.assert_allclose(np.stack([columns[c] for c in 'xyz'], axis=1),
                                   offline.position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.stack([columns[c] for c in ('fx', 'fy', 'fz')], axis=1),
                                   offline.force, rtol=0, atol=1e-9)
        summary = json.loads((tmp_path / scheme / 'summary.json').read_text())
        assert summary['scheme'] == scheme
        assert summary['settling_time'] == offline.summary()['settling_time']
    assert domains['discrete'] != domains['continuous'], domains
    fault_matrix.add('isolation', 'two dftc_sim runs started together (discrete, continuous)',
                     None, f'each on a free domain of its own ({elapsed:.1f} s for both); '
                     'each run.csv equals its offline run (1e-12 m)')


def test_a_second_publisher_on_a_loop_topic_fails_the_run_naming_it(tmp_path, probe,
                                                                    fault_matrix):
    from dftc_ros.ros import qos
    from geometry_msgs.msg import WrenchStamped
    domain = os.environ['ROS_DOMAIN_ID']  # the probe's: the stray node is on the run's domain
    out = tmp_path / 'out'
    process = sim(out, '--domain', domain, '--namespace', '/shared')
    try:
        running(process, out)
        added = time.monotonic()
        stray = probe.node.create_publisher(WrenchStamped, '/shared/force_setpoint',
                                            qos.CONTROL)
        err = finish(process)
        elapsed = time.monotonic() - added
    finally:
        if process.poll() is None:
            process.kill()
    del stray
    assert process.returncode == 1, err
    line = error_line(err)
    assert 'a second publisher on /shared/force_setpoint: node /dftc_test_probe' in line, line
    assert f'ROS_DOMAIN_ID={domain}' in line
    assert not (out / 'summary.json').exists()
    fault_matrix.add('isolation', "a stray node publishes on force_setpoint in the run's "
                     'domain and namespace', elapsed,
                     'dftc_sim exit 1 naming the stray node; no results written')


# ---- 13. Killed runs -------------------------------------------------------------------------

def test_kill_9_of_dftc_sim_takes_its_nodes_along_and_the_bag_recovers(tmp_path, fault_matrix):
    from dftc_ros.sim.recorder import unfinished_messages
    out = tmp_path / 'out'
    mcap = out / 'bag' / 'bag.mcap'
    process = sim(out)
    pids = {}
    try:
        pids = running(process, out)
        time.sleep(1.0)  # another flush of the bag
        environment = Path(f'/proc/{pids["lgvi_plant"]}/environ').read_bytes().split(b'\0')
        in_file = sum(topic == '/odom' for topic, *_ in unfinished_messages(mcap))
        killed = time.monotonic()
        process.kill()
        err = finish(process)
        wait_until(lambda: not any(alive(pid) for pid in pids.values()), 10,
                   'the nodes to end after their supervisor')
        elapsed = time.monotonic() - killed
    finally:
        for pid in pids.values():
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
    # the nodes ran on the domain dftc_sim picked and printed
    domain = re.search(r'ROS_DOMAIN_ID=(\d+)', err).group(1)
    assert f'ROS_DOMAIN_ID={domain}'.encode() in environment
    assert not (out / 'bag' / 'metadata.yaml').exists()  # a killed writer finishes nothing
    assert main(['--recover', str(out / 'bag'), '--quiet']) == 0
    from rosbags.rosbag2 import Reader
    with Reader(out / 'bag') as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    # all that was in the file a moment before the kill, and more than the first second
    assert counts['/odom'] >= in_file > 0, (counts, in_file)
    fault_matrix.add('process', 'kill -9 of dftc_sim mid-run', elapsed,
                     'its nodes get SIGTERM (PR_SET_PDEATHSIG) and end; the bag, flushed each '
                     f'second, is completed by dftc_sim --recover ({counts["/odom"]} odom)')


def test_two_interrupts_a_tenth_apart_do_not_cut_the_clean_up_short(tmp_path, fault_matrix):
    out = tmp_path / 'out'
    process = sim(out)
    try:
        pids = running(process, out)
        sent = time.monotonic()
        process.send_signal(signal.SIGINT)
        time.sleep(0.1)
        process.send_signal(signal.SIGINT)
        err = finish(process)
        elapsed = time.monotonic() - sent
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, err
    assert 'Traceback' not in err
    for name, pid in pids.items():
        assert not alive(pid), f'{name} (pid {pid}) left behind'
    from rosbags.rosbag2 import Reader
    with Reader(out / 'bag') as reader:  # closed: metadata.yaml and the MCAP summary
        assert reader.message_count > 0
    fault_matrix.add('process', 'two SIGINT to dftc_sim 0.1 s apart', elapsed,
                     'exit 130 after the full clean-up: every node stopped, bag closed')


# ---- 14. Data loss ---------------------------------------------------------------------------

def test_a_disk_too_small_for_the_run_is_refused_before_anything_starts(tmp_path, capsys,
                                                                        fault_matrix):
    out = tmp_path / 'out'
    started = time.monotonic()
    # 1e11 steps of 6 kB: no disk has that room
    code = main(['--dt', '1e-4', '--t-final', '1e7', '--out', str(out), '--no-plots', '--quiet'])
    elapsed = time.monotonic() - started
    assert code == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'not enough disk space for the run' in err, err
    assert not (out / 'logs').exists() and not (out / 'bag').exists()
    fault_matrix.add('data', "free disk space below the run's estimate", elapsed,
                     'exit 1 in one line before any node starts')


def test_a_full_disk_mid_run_stops_it_in_one_line_and_keeps_the_bag(tmp_path, capsys,
                                                                    monkeypatch, fault_matrix):
    from rosbags.rosbag2 import Writer
    write = Writer.write
    first = []

    def failing_write(self, connection, timestamp, data):
        first[:] = first or [time.monotonic()]
        if time.monotonic() - first[0] > 3.0:  # the disk fills after two flushes of the bag
            raise OSError(errno.ENOSPC, 'No space left on device')
        return write(self, connection, timestamp, data)

    monkeypatch.setattr(Writer, 'write', failing_write)
    out = tmp_path / 'out'
    started = time.monotonic()
    code = main(['--params-file', os.path.join(CONFIG, 'paper_dt0p01.yaml'), '--t-final', '60',
                 '--out', str(out), '--no-plots', '--quiet', '--timeout', '60'])
    elapsed = time.monotonic() - started
    assert code == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1, err
    assert 'cannot write the bag' in err and 'no space left on the device' in err
    assert f'dftc_sim --recover {out / "bag"}' in err
    assert not (out / 'summary.json').exists()
    monkeypatch.setattr(Writer, 'write', write)
    from dftc_ros.sim.recorder import recover_bag
    counts = recover_bag(out / 'bag')
    assert counts['/odom'] > 100, counts
    fault_matrix.add('data', 'disk full while recording (ENOSPC on a bag write)', elapsed,
                     'run stopped, exit 1 in one line; what reached the file is kept and '
                     'dftc_sim --recover completes it')


def test_a_failed_run_in_a_reused_out_leaves_no_older_results(tmp_path, fault_matrix):
    out = tmp_path / 'out'
    assert main(['--offline', '--t-final', '1', '--out', str(out), '--quiet']) == 0
    assert (out / 'summary.json').exists() and (out / 'errors_thrust.png').exists()
    process = sim(out, '--timeout', '0.5', '--quiet', t_final='1')
    err = finish(process)
    assert process.returncode == 1, err
    assert 'timed out' in error_line(err)
    left = sorted(p.name for p in out.iterdir())
    assert left == ['bag', 'logs', 'params.yaml'], left  # the failed run's own files only
    fault_matrix.add('data', 'a run that fails in an --out holding an older run', None,
                     'the older run.csv, summary.json, plots are gone before it starts: only '
                     "the failed run's logs and bag remain")


def test_a_stalled_recorder_ends_the_run_counting_the_lost_samples(tmp_path, fault_matrix):
    for stop in (4.0, 10.0):                 # a loaded machine may loop slower: stop longer
        out = tmp_path / f'out{stop:g}'
        process = sim(out, '--quiet')
        try:
            running(process, out)
            process.send_signal(signal.SIGSTOP)  # the recorder is a thread of dftc_sim
            time.sleep(stop)                     # the loop runs on, > 1000 samples at 300+/s
            resumed = time.monotonic()
            process.send_signal(signal.SIGCONT)
            err = finish(process)
            elapsed = time.monotonic() - resumed
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGCONT)
                process.kill()
        if process.returncode != 0:          # 0: the loop never outran the 1000-deep queues
            break
    assert process.returncode == 1, err
    line = error_line(err)
    # or, when Fast DDS's shared memory lost the stopped recorder (about 1 run in 8), it
    # hears nothing more and says so after DEAF_AFTER s: the test below
    assert 'the recorder lost samples' in line or 'heard nothing of the loop' in line, line
    lost = {name: int(n) for name, n in
            re.findall(r'(odom|force_setpoint|certificate) (\d+)', line)}
    assert set(lost) == {'odom', 'force_setpoint', 'certificate'}, line
    assert lost['odom'] > 0 and lost['force_setpoint'] > 0, line
    assert not (out / 'summary.json').exists()
    fault_matrix.add('data', 'dftc_sim (its recorder) stopped 4 s by SIGSTOP mid-run', elapsed,
                     f'exit 1 on resuming, counting the lost samples per topic (odom '
                     f'{lost["odom"]}, force_setpoint {lost["force_setpoint"]})')


def test_a_loop_that_goes_silent_ends_the_run_after_deaf_after(tmp_path, fault_matrix):
    # a frozen lockstep plant: the controller waits for its odometry and nothing times out;
    # the old dftc_sim waited for its --timeout (here 120 s), with nothing said
    out = tmp_path / 'out'
    process = sim(out, '--quiet', '--timeout', '120')
    plant = None
    try:
        plant = running(process, out)['lgvi_plant']
        os.kill(plant, signal.SIGSTOP)
        frozen = time.monotonic()
        err = finish(process, timeout=DEAF_AFTER + 40)   # + the stop's graces: it ignores SIGINT
        elapsed = time.monotonic() - frozen
    finally:
        if plant is not None:
            try:
                os.kill(plant, signal.SIGCONT)
            except ProcessLookupError:
                pass
        if process.poll() is None:
            process.kill()
    assert process.returncode == 1, err
    line = error_line(err)
    # a recorder that lagged the loop when the plant froze may first find samples lost (the
    # older message, within 2 s; seen once in four runs, not explained); else the silence,
    # after the paper file's force_timeout (5 s) + 1 s
    silent = 'the recorder heard nothing of the loop for 6 s after k = ' in line  # 5 s + 1
    assert silent or 'the recorder lost samples' in line, line
    assert re.search(r'odom [1-9]\d*, force_setpoint [1-9]\d*, certificate [1-9]\d* of k = 0',
                     line), line
    fault_matrix.add('process', 'lgvi_plant frozen (SIGSTOP) mid-run under dftc_sim (lockstep)',
                     elapsed, 'exit 1 after 6 s of silence, naming the last k '
                     'heard and the samples the bag lacks (was: waited for --timeout)'
                     if silent else 'exit 1, counting the samples the lagging recorder lost')


# ---- 15. Inconsistent configuration ----------------------------------------------------------

MISMATCH = ('lgvi_plant:\n  ros__parameters:\n    dt: 0.02\n'
            'fts_controller:\n  ros__parameters:\n    dt: 0.01\n')
FAR_START = ('lgvi_plant:\n  ros__parameters:\n    initial_position: [20000.0, 0.0, 0.0]\n')


@pytest.mark.parametrize('text, args, fragments', [
    (MISMATCH, [], ('disagree on dt', 'lgvi_plant 0.02 s', 'fts_controller 0.01 s')),
    (FAR_START, [], ('initial_position', 'position_limit')),
    (None, ['--dt', '10', '--t-final', '5'], ('less than one step',)),
    (None, ['--timeout', 'nan'], ('--timeout', 'nan')),
    (None, ['--domain', '300'], ('--domain', '0-232')),
    (None, ['--namespace', 'uav 1'], ('--namespace',)),
], ids=['dt-mismatch', 'start-beyond-limit', 'zero-steps', 'timeout-nan', 'domain',
        'namespace'])
def test_the_ros_path_refuses_bad_configurations_up_front(tmp_path, capsys, text, args,
                                                          fragments, fault_matrix):
    argv = list(args)
    if text is not None:
        (tmp_path / 'p.yaml').write_text(text)
        argv += ['--params-file', str(tmp_path / 'p.yaml')]
    started = time.monotonic()
    code = main([*argv, '--out', str(tmp_path / 'o'), '--no-plots'])  # no --offline
    elapsed = time.monotonic() - started
    assert code == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('dftc_sim: error: '), err
    for fragment in fragments:
        assert fragment in err, err
    assert not (tmp_path / 'o').exists()  # nothing started, nothing written
    assert elapsed < 5
    fault_matrix.add('configuration', f'dftc_sim over ROS: {fragments[0]}', elapsed,
                     'exit 2 in one line before any node starts')


def test_a_typo_in_a_wildcard_section_is_warned_about(tmp_path, capsys, fault_matrix):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    dtt: 0.01\n    robot_name: uav1\n'
                    '    qos_overrides./odom.publisher.depth: 10\n')
    code = main(['--offline', '--params-file', str(path), '--t-final', '0.5',
                 '--out', str(tmp_path / 'o'), '--quiet', '--no-plots'])
    assert code == 0
    err = capsys.readouterr().err
    assert err.count('\n') == 1, err  # one warning; robot_name and qos_overrides are for others
    assert err.startswith(f'warning: {path}: wildcard section') and "'dtt'" in err, err
    assert "did you mean 'dt'?" in err
    fault_matrix.add('configuration', 'a typo (dtt) in a /** section', None,
                     'one warning on stderr naming the closest parameter; the run goes on, as '
                     'the nodes ignore unknown /** keys')
