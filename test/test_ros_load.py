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

import importlib.util
import os
from pathlib import Path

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
def test_beside_a_busy_process_a_core_the_vehicle_hovers_within_5_cm_for_60_s():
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
