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

"""The closed loop over real node processes and DDS equals the offline core, sample by sample."""

import os
import subprocess
import sys

from conftest import CONFIG
from dftc_ros.config import load_params, scenario_of, with_overrides
from dftc_ros.core.simulate import run_scenario
from dftc_ros.sim.orchestrate import ros_run
from dftc_ros.sim.recorder import header_stamp_ns
import numpy as np
import pytest
from rosbags.rosbag2 import Reader

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
def test_ros_run_equals_offline_run(tmp_path, scheme):
    params = with_overrides(load_params(os.path.join(CONFIG, 'paper_dt0p05.yaml')),
                            {'scheme': scheme})
    ros = ros_run(params, tmp_path, quiet=True, timeout=90)
    ref = run_scenario(scenario_of(params))
    assert ros.t.shape == ref.t.shape == (201,)
    assert np.max(np.abs(ros.position - ref.position)) <= 1e-12
    assert np.max(np.abs(ros.force - ref.force)) <= 1e-9
    np.testing.assert_allclose(ros.lyapunov, ref.lyapunov, rtol=1e-12, atol=1e-300)
    np.testing.assert_array_equal(ros.saturated, ref.saturated)
    summary = ros.summary()
    # the recorder's figures of merit are the offline run's (the same metrics_of)
    assert summary['samples'] == ref.summary()['samples'] == 201
    assert summary['settling_time'] == ref.summary()['settling_time']
    if scheme == 'discrete':  # Table I targets hold over topics
        assert summary['dV_max'] <= 1e-20
        assert summary['final_position_error'] <= 1e-9
    else:
        assert summary['dV_max'] > 1e-7


def test_bag_is_a_rosbag2_mcap_with_every_topic(tmp_path):
    params = with_overrides(load_params(os.path.join(CONFIG, 'paper_dt0p1.yaml')),
                            {'t_final': 3.0})
    ros_run(params, tmp_path, quiet=True, timeout=90)
    bag = tmp_path / 'bag'
    assert 'storage_identifier: mcap' in (bag / 'metadata.yaml').read_text()
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
    for topic in ('/odom', '/force_setpoint', '/reference', '/certificate'):
        assert counts[topic] >= (1 if topic == '/reference' else 31), (topic, counts[topic])
    # /clock every clock_decimation = 10 steps, and at the last step
    assert params['lgvi_plant'].clock_decimation == 10
    with Reader(bag) as reader:
        ticks = {round(header_stamp_ns(raw) / 1e8) for c, _, raw in reader.messages()
                 if c.topic == '/clock'}
    assert ticks >= {0, 10, 20, 30}, sorted(ticks)
    assert types['/odom'] == 'nav_msgs/msg/Odometry'
    assert types['/force_setpoint'] == 'geometry_msgs/msg/WrenchStamped'
    assert types['/reference'] == 'trajectory_msgs/msg/MultiDOFJointTrajectory'
    assert counts['/diagnostics'] >= 1


def test_dftc_sim_command_writes_run_files(tmp_path):
    out = tmp_path / 'run'
    result = subprocess.run(
        [sys.executable, '-m', 'dftc_ros.sim.cli', '--params-file',
         os.path.join(CONFIG, 'paper_dt0p1.yaml'), '--t-final', '2', '--out', str(out)],
        capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert 'Traceback' not in result.stderr
    header = (out / 'run.csv').read_text().splitlines()[0].split(',')
    assert header[:14] == ['t', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'xd', 'yd', 'zd',
                           'fx', 'fy', 'fz', 'V']
    assert len((out / 'run.csv').read_text().splitlines()) == 1 + 21
    assert (out / 'errors_thrust.png').stat().st_size > 10_000
    assert (out / 'bag' / 'metadata.yaml').exists()
