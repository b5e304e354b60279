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

"""dftc_sim under process faults: a dead node ends the run at once, naming it."""

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time

from conftest import CONFIG, wait_until
import pytest

pytestmark = pytest.mark.ros


def children(pid):
    """List the PIDs of the direct children of ``pid`` (Linux /proc)."""
    found = []
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            found += [int(c) for c in (task / 'children').read_text().split()]
        except OSError:
            continue  # a thread that ended meanwhile (seen once: FileNotFoundError)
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


def stale_segments():
    """Names of Fast DDS shared-memory lock files that nobody holds (a killed process's)."""
    from dftc_ros.sim.orchestrate import stale_shared_memory
    return {lock.name for lock in stale_shared_memory()}


@pytest.mark.parametrize('victim', ['fts_controller', 'lgvi_plant', 'trajectory_publisher'])
def test_killed_node_ends_dftc_sim_naming_it(tmp_path, victim, fault_matrix):
    stale_before = stale_segments()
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
    left = stale_segments() - stale_before
    assert not left, f'shared-memory segments left behind: {sorted(left)}'
    fault_matrix.add('process', f'kill -9 {victim} during dftc_sim', elapsed,
                     f'dftc_sim exit 1 naming {victim} and its last log lines; no process '
                     'and no shared-memory segment left')


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_to_dftc_sim_stops_everything_and_keeps_the_bag(tmp_path, sig, fault_matrix):
    sim = start_sim(tmp_path)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(sim.stderr), daemon=True)
    reader.start()
    try:
        pids = wait_until(lambda: len(node_pids(sim)) == 3 and node_pids(sim), 30,
                          'the three node processes')
        # mid-run: once its progress line says the recorder has samples (a fixed wait let a
        # loaded machine signal it before the first sample: an empty bag)
        wait_until(lambda: any('/60 s' in line for line in lines), 60, 'the run under way')
        sent = time.monotonic()
        sim.send_signal(sig)
        sim.wait(30)
        elapsed = time.monotonic() - sent
        reader.join(10)
        err = ''.join(lines)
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
    fault_matrix.add('process', f'{signal.Signals(sig).name} to dftc_sim mid-run', elapsed,
                     'exit 130, every node stopped, bag closed and readable')


def test_lockstep_plant_without_controller_times_out(launch, fault_matrix):
    plant = launch('lgvi_plant', '--params-file', os.path.join(CONFIG, 'paper_dt0p01.yaml'),
                   '-p', 'force_timeout:=1.0')
    started = time.monotonic()
    assert plant.proc.wait(30) == 1
    elapsed = time.monotonic() - started
    log = plant.log_path.read_text()
    assert 'no force_setpoint for t = 0.000000 s (step 0) within force_timeout = 1.0 s' in log
    assert 'Traceback' not in log
    fault_matrix.add('timing', 'lockstep plant gets no force (controller absent; from the '
                     'launch, force_timeout 1 s)', elapsed,
                     'plant logs the missing step and exits 1 after force_timeout; no hang')


def test_lockstep_plant_ignores_wrong_duplicate_and_late_forces(launch, probe, fault_matrix):
    from dftc_ros.ros import conversions as cv
    from dftc_ros.ros import qos
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    launch('lgvi_plant', '--params-file', os.path.join(CONFIG, 'paper_dt0p01.yaml'),
           '-p', 'force_timeout:=30.0')
    odom_sub, odoms = probe.collect(Odometry, '/odom')
    force_pub = probe.node.create_publisher(WrenchStamped, '/force_setpoint', qos.CONTROL)
    probe.matched(odom_sub)
    wait_until(lambda: force_pub.get_subscription_count() > 0, 20, 'the plant to match')

    def latest():
        return max(cv.from_time(m.header.stamp) for m in list(odoms))

    def send(k, force=(0.0, 0.0, -39.24)):
        force_pub.publish(cv.force_to_wrench(force, k * 10_000_000, 'odom_ned'))

    wait_until(lambda: odoms, 10, 'odometry')
    sent = time.monotonic()
    send(5)                                    # a force for a future step
    send(-1 + 1_000_000)                       # far out of order
    time.sleep(0.6)                            # two re-sends of odom_0 pass meanwhile
    assert latest() == 0
    send(0)                                    # the awaited one
    wait_until(lambda: latest() == 10_000_000, 10, 'the step to k = 1')
    send(0)                                    # a duplicate of it
    time.sleep(0.6)
    assert latest() == 10_000_000
    del sent
    fault_matrix.add('timing', 'forces for the wrong step, out of order and duplicated',
                     None, 'ignored by stamp; the plant steps once per force that answers '
                     'its current sample')


def test_realtime_plant_applies_stale_force_policy(launch, probe, fault_matrix):
    from nav_msgs.msg import Odometry
    plant = launch('lgvi_plant', '--params-file', os.path.join(CONFIG, 'paper_dt0p01.yaml'),
                   '-p', 'mode:=realtime', '-p', 'force_timeout:=0.3', '-p', 't_final:=0.0',
                   '-p', 'wait_for_controller:=false')  # step from the start, no setpoint
    odom_sub, odoms = probe.collect(Odometry, '/odom')
    probe.matched(odom_sub)
    started = time.monotonic()
    wait_until(lambda: 'applying stale_force = zero' in plant.log_path.read_text(), 10,
               'the stale force warning')
    elapsed = time.monotonic() - started
    wait_until(lambda: len(odoms) > 20, 10, 'realtime odometry')
    fault_matrix.add('timing', 'realtime plant: force setpoints stop (force_timeout 0.3 s)',
                     elapsed, 'plant warns once and applies stale_force (zero); keeps '
                     'stepping at 1/Δt')
