"""dftc_sim under process faults: a dead node ends the run at once, naming it."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import CONFIG, wait_until

pytestmark = pytest.mark.ros


def children(pid):
    """PIDs of the direct children of ``pid`` (Linux /proc)."""
    found = []
    for task in Path(f'/proc/{pid}/task').iterdir():
        found += [int(c) for c in (task / 'children').read_text().split()]
    return found


def command_name(pid):
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
    except OSError:
        return []


def alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f'/proc/{pid}/stat').read_text().split()[2] != 'Z'


def start_sim(tmp_path, t_final='60'):
    return subprocess.Popen(
        [sys.executable, '-m', 'dftc_ros.sim.cli', '--params-file',
         os.path.join(CONFIG, 'paper_dt0p01.yaml'), '--t-final', t_final, '--out',
         str(tmp_path / 'out'), '--no-plots'],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def node_pids(sim):
    pids = {}
    for pid in children(sim.pid):
        for part in command_name(pid):
            for name in ('lgvi_plant', 'fts_controller', 'trajectory_publisher'):
                if part.endswith(name.encode()):
                    pids[name] = pid
    return pids


@pytest.mark.parametrize('victim', ['fts_controller', 'lgvi_plant', 'trajectory_publisher'])
def test_killed_node_ends_dftc_sim_naming_it(tmp_path, victim):
    sim = start_sim(tmp_path)
    try:
        pids = wait_until(lambda: len(node_pids(sim)) == 3 and node_pids(sim), 30,
                          'the three node processes')
        bag = tmp_path / 'out' / 'bag'
        wait_until(lambda: (tmp_path / 'out' / 'logs' / 'lgvi_plant.log').exists()
                   and bag.exists(), 30, 'the run to start')
        time.sleep(1.0)  # let the loop run
        killed = time.monotonic()
        os.kill(pids[victim], signal.SIGKILL)
        _, err = sim.communicate(timeout=30)
        elapsed = time.monotonic() - killed
    finally:
        if sim.poll() is None:
            sim.kill()
    assert sim.returncode == 1, err
    assert f'node {victim} exited with code -9' in err
    assert 'Traceback' not in err
    # Detection is a 50 ms poll; the rest is stopping the others. Bound generously on a
    # shared machine and report the figure.
    assert elapsed < 10, f'dftc_sim took {elapsed:.2f} s to exit'
    for name, pid in pids.items():
        assert not alive(pid), f'{name} (pid {pid}) left behind'


def test_sigint_to_dftc_sim_stops_everything_and_keeps_the_bag(tmp_path):
    sim = start_sim(tmp_path)
    try:
        pids = wait_until(lambda: len(node_pids(sim)) == 3 and node_pids(sim), 30,
                          'the three node processes')
        time.sleep(2.0)
        sim.send_signal(signal.SIGINT)
        _, err = sim.communicate(timeout=30)
    finally:
        if sim.poll() is None:
            sim.kill()
    assert sim.returncode == 130, err
    assert 'Traceback' not in err
    for name, pid in pids.items():
        assert not alive(pid), f'{name} (pid {pid}) left behind'
    from rosbags.rosbag2 import Reader
    with Reader(tmp_path / 'out' / 'bag') as reader:
        assert reader.message_count > 0
