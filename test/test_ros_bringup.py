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

"""dftc_bringup: two vehicles live until one Ctrl-C, supervised, nothing left behind."""

import os
import signal
import subprocess
import sys
import time

from conftest import wait_until
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
import pytest
from std_msgs.msg import Float64MultiArray

pytestmark = pytest.mark.ros


def interrupt(bringup) -> str:
    """Ctrl-C the bring-up, as a terminal would; return its stderr."""
    bringup.send_signal(signal.SIGINT)
    try:
        return bringup.communicate(timeout=20)[1]
    except subprocess.TimeoutExpired:
        bringup.kill()
        raise


def pids(pattern: str) -> list[int]:
    done = subprocess.run(['pgrep', '-f', pattern], capture_output=True, text=True)
    return [int(p) for p in done.stdout.split()]


def test_two_vehicles_fly_until_one_ctrl_c_and_a_dead_node_comes_back(tmp_path, probe,
                                                                      fault_matrix):
    tag = f'b{os.getpid()}'
    one, two = f'{tag}_uav1', f'{tag}_uav2'
    bringup = subprocess.Popen(
        [sys.executable, '-m', 'dftc_ros.sim.bringup', '--namespace', one, '--namespace', two,
         '--set', 'fts_controller:beta:=0.02', '--logs', str(tmp_path / 'logs'),
         '--record', str(tmp_path / 'live')], stderr=subprocess.PIPE, text=True,
        env=dict(os.environ, PYTHONUNBUFFERED='1'))
    boxes = {ns: probe.collect(Odometry, f'/{ns}/odom')[1] for ns in (one, two)}
    controller = f'fts_controller --ros-args .*__ns:=/{one} '
    try:
        for ns, box in boxes.items():
            wait_until(lambda box=box: len(box) > 20, 30, f'odometry of {ns}')
        first = wait_until(lambda: pids(controller), 10, 'the controller process')
        killed = time.monotonic()
        os.kill(first[0], signal.SIGKILL)           # supervised: it is started again
        wait_until(lambda: [p for p in pids(controller) if p not in first], 10,
                   'the controller started again')
        back = time.monotonic() - killed
        count = len(boxes[two])
        wait_until(lambda: len(boxes[two]) > count + 20, 10, 'the other vehicle flying on')
    finally:
        err = interrupt(bringup)
    assert bringup.returncode == 0, err
    assert f'up: 6 nodes (/{one}, /{two})' in err and 'starting it again (1/3)' in err, err
    assert 'bag closed' in err and (tmp_path / 'live' / 'bag' / 'metadata.yaml').exists()
    wait_until(lambda: pids(f'__ns:=/{tag}_') == [], 2, 'no node left behind')
    fault_matrix.add('process', 'dftc_bringup: a controller of two vehicles killed (-9)', back,
                     'started again by the supervisor, the other vehicle flies on; one Ctrl-C '
                     'stops all six nodes and closes the bag, nothing left behind')


def test_bringup_flies_rotorpy_on_the_wall_clock_until_ctrl_c(tmp_path, probe):
    # rotorpy_plant in realtime, odometry stamped with the wall clock; the controller on its
    # own timer (sampling:=timer) with the vehicle's mass from config/rotorpy_helix.yaml
    ns = f'r{os.getpid()}'
    bringup = subprocess.Popen(
        [sys.executable, '-m', 'dftc_ros.sim.bringup', '--plant', 'rotorpy', '--namespace', ns,
         '--logs', str(tmp_path / 'logs')], stderr=subprocess.PIPE, text=True,
        env=dict(os.environ, PYTHONUNBUFFERED='1'))
    _, odometry = probe.collect(Odometry, f'/{ns}/odom')
    _, accel = probe.collect(Vector3Stamped, f'/{ns}/accel_setpoint')
    _, certificates = probe.collect(Float64MultiArray, f'/{ns}/certificate')
    try:
        wait_until(lambda: len(accel) > 100, 60, 'acceleration setpoints from the controller')
        wait_until(lambda: len(certificates) > 100, 30, 'answers of the law (certificates)')
        with probe.lock:
            last = odometry[-1]
        stamp = last.header.stamp.sec + last.header.stamp.nanosec * 1e-9
        assert abs(stamp - time.time()) < 30.0         # the wall clock, not a simulated one (~0 s)
    finally:
        err = interrupt(bringup)
    assert bringup.returncode == 0, err
    assert f'up: 3 nodes (/{ns})' in err, err
    log = (tmp_path / 'logs' / f'{ns}_fts_controller.log').read_text()
    assert 'sampling on timer' in log and 'Traceback' not in log
    wait_until(lambda: pids(f'__ns:=/{ns}') == [], 2, 'no node left behind')
