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
The load test (issue 19): the nodes on the wall clock beside one busy process a core.

Real processes, deliberately CPU-bound: the busy processes run at the nodes' priority. The
assertions are the issue's bounds on the flight (metres, counts), never on wall-clock speed.
"""

import contextlib
import importlib.util
import os
from pathlib import Path
import subprocess
import sys
import time

from conftest import wait_until
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
CORES = len(os.sched_getaffinity(0))


def external_odometry():
    spec = importlib.util.spec_from_file_location('external_odometry',
                                                  REPO / 'bench' / 'external_odometry.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.ros
def test_beside_a_busy_process_a_core_the_vehicle_hovers_within_5_cm_for_60_s(fault_matrix):
    # a user's vehicle (50 ms force lag, drag, 100 Hz wall-stamped odometry with 2 ms jitter)
    # under `fts_controller -p sampling:=timer`: before, DDS delivered odometry 0.5-0.9 s late
    # at load 6, it was refused, the failsafe held the hover thrust open loop and the vehicle
    # drifted 8 m. /diagnostics repeats a lasting ERROR at least once a second: an ERROR loop
    # over 60 s is tens of them, a late sample refused now and then a few
    result = external_odometry().fly(60.0, 100.0, 0.002, 0.05, 0.1, 0.5,
                                     int(os.environ['ROS_DOMAIN_ID']), busy=CORES)
    assert result['busy_processes'] == CORES and result['seconds'] >= 60.0
    assert result['finite'] and result['forces'] > 0.5 * result['ticks_expected'], result
    assert result['max_error_after_5s_m'] < 0.05, result
    assert result['controller_errors'] <= 10, result
    assert np.isfinite(result['hover_error_m']) and result['hover_error_m'] < 0.05
    fault_matrix.add('load', f"{CORES} busy processes (one a core, the nodes' priority) beside "
                     'fts_controller -p sampling:=timer on the wall clock, an external vehicle '
                     '(50 ms lag, 100 Hz odometry), 60 s', None,
                     f'hover within {result["max_error_after_5s_m"] * 1000:.1f} mm after 5 s '
                     f'(bound 5 cm); {result["controller_errors"]} ERROR statuses (a late sample '
                     f'refused, not a loop); forces on {result["force_share"]:.0%} of the ticks')


@contextlib.contextmanager
def busy(count: int):
    """``count`` busy processes at this process's priority (the nodes' too)."""
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass']) for _ in range(count)]
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


@pytest.mark.ros
def test_the_readme_realtime_example_under_load_holds_within_10_cm_or_halts_saying_why(
        probe, launch, fault_matrix):
    # issue 19: the README's realtime rotorpy example at load 6.5 climbed to 16.7 m and fell to
    # -38 m; here beside one busy process a core it was lost 30 m off, skipping ahead at a
    # real-time factor of 0.31. Now: within 10 cm, or halted with the reason, the vehicle held
    pytest.importorskip('rotorpy')
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from nav_msgs.msg import Odometry
    _, odom = probe.collect(Odometry, 'odom')
    _, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
    with busy(CORES):
        launch('rotorpy_plant', '-p', 'odom_rate:=100.0', '-p', 'initial_position:=[0.0,0.0,1.0]')
        launch('fts_controller', '-p', 'sampling:=timer', '-p', 'mass:=0.5')
        launch('trajectory_publisher', '-p', 'type:=hover', '-p', 'centre:=[0.0,0.0,1.0]')

        def plant():
            with probe.lock:
                return [s for d in diagnostics for s in d.status if 'rotorpy' in s.name]
        wait_until(lambda: [s for s in plant() if s.message.startswith(('running', 'halted'))],
                   60, 'the plant running')
        started = time.monotonic()
        while time.monotonic() - started < 20.0 and not [
                s for s in plant() if s.message.startswith('halted')]:
            time.sleep(0.1)
    with probe.lock:
        stamps = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in odom])
        error = np.array([np.linalg.norm((m.pose.pose.position.x, m.pose.pose.position.y,
                                          m.pose.pose.position.z - 1.0)) for m in odom])
    halted = [s for s in plant() if s.message.startswith('halted')]
    if halted:
        assert halted[0].level == DiagnosticStatus.ERROR
        assert 'use mode lockstep' in halted[0].message
        # the claim: it halts saying why, not lost 30 m off later, and holds until then.
        # Before the plant took its queued commands at each step it flew them a backlog old,
        # climbing 0.1-0.8 m in 6 runs of 6 here (once 15 m) before it halted; now 1-5 mm
        assert error.max() < 0.1, 'off by more than 10 cm before it halted'
        factor = float({v.key: v.value for v in halted[0].values}['real_time_factor'])
        outcome = (f'halted after {time.monotonic() - started:.1f} s: ERROR "halted: the '
                   f'machine cannot integrate the vehicle in real time ..." (real_time_factor '
                   f'{factor:.2f}), the vehicle held {error[-1] * 100:.1f} cm off, at most '
                   f'{error.max() * 100:.1f} cm (was lost 30 m off)')
    else:
        assert error[stamps > stamps[0] + 5.0].max() < 0.1
        outcome = f'held within {error[stamps > stamps[0] + 5.0].max() * 100:.1f} cm'
    fault_matrix.add('load', f"the README's realtime rotorpy example beside {CORES} busy "
                     'processes', None, outcome)
