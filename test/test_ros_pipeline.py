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
from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.flight import fly_stream, Stream
from dftc_ros.core.simulate import run_scenario
from dftc_ros.sim.orchestrate import ros_run
from dftc_ros.sim.recorder import header_stamp_ns, TYPESTORE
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


def test_ros_run_with_odometry_lost_for_0_7_s_equals_the_offline_loop(tmp_path, fault_matrix):
    # issue 16: ROS = offline with a fault in it. lgvi_plant drops the odometry of t_k in
    # [1.0, 1.7) s (its fault injection), the stream model loses the same samples: the
    # controller's loop (screening, status, the vehicle drifting on the last force held and
    # then clipped) flies the same forces both ways. odom_timeout is above the loss: in
    # lockstep the lost 0.7 s take no wall time, and the watchdog also looks on the steady
    # clock, so a failsafe cannot be the same both ways (the failsafe's own parity is
    # in-process, test_core_flight.py)
    params = with_overrides(load_params(os.path.join(CONFIG, 'paper_dt0p01.yaml')),
                            {'t_final': 3.0, 'odom_timeout': 1.0, 'odom_dropout_start': 1.0,
                             'odom_dropout_duration': 0.7})
    ros = ros_run(params, tmp_path, quiet=True, timeout=90)
    flight = fly_stream(params['fts_controller'], params['lgvi_plant'],
                        params['trajectory_publisher'], Stream(lost=((1.0, 1.7),)), 3.0)
    offline = flight.run('discrete', 0.01, 3.0)
    ks = np.round(ros.t / 0.01).astype(int)
    assert len(ks) == 301 - 70 and not set(ks) & set(range(100, 170))
    np.testing.assert_array_equal(ros.t, offline.t)
    assert np.max(np.abs(ros.position - offline.position)) <= 1e-12
    assert np.max(np.abs(ros.force - offline.force)) <= 1e-9
    np.testing.assert_allclose(ros.lyapunov, offline.lyapunov, rtol=1e-12, atol=1e-300)
    # the status of each answer (certificate_fields' level), and the codes on /diagnostics
    # ('waiting', before the first answer, may go out before the recorder hears it); a
    # loaded machine made this run read 'late' before the rule looked at the node clock
    levels, codes = {}, set()
    with Reader(tmp_path / 'bag') as reader:
        for connection, _, raw in reader.messages():
            if connection.topic == '/certificate_fields':
                msg = TYPESTORE.deserialize_cdr(raw, connection.msgtype)
                levels.setdefault(header_stamp_ns(raw) // 10_000_000, msg.status[0].level)
            elif connection.topic == '/diagnostics':
                for status in TYPESTORE.deserialize_cdr(raw, connection.msgtype).status:
                    if status.name.endswith('FTS law'):
                        codes |= {v.value for v in status.values if v.key == 'code'}
    # (certificate_fields goes out only once the controller has seen its reader: from the
    # first watchdog look after the recorder matched, well before the loss here)
    assert set(range(100, 301)) - set(range(100, 170)) <= set(levels)
    answered = {round(t / 0.01): level for t, level, _ in flight.answers}
    assert {k: levels[k] for k in ks if k in levels} == {k: answered[k] for k in levels}
    assert any(answered.values())                             # the clipped answers
    assert codes - {'waiting'} == {code for _, _, code in flight.statuses} - {'waiting'} == {
        'tracking', 'clipped'}
    fault_matrix.add(
        'stream', 'odometry lost for 0.7 s in a lockstep run (lgvi_plant odom_dropout_start, '
        'odom_dropout_duration), against the offline loop losing the same samples', None,
        f'the same run both ways: forces within {np.max(np.abs(ros.force - offline.force)):.1e}'
        f' N, positions within {np.max(np.abs(ros.position - offline.position)):.1e} m, the '
        'level of every answer, the codes tracking then clipped (the vehicle drifted on the '
        'last force held); no failsafe (the loss is below odom_timeout 1 s)')


def test_a_ros_run_that_could_not_end_is_refused_before_anything_starts(tmp_path):
    # a timer controller never answers t_0 under /clock (it hung 120 s, then "timed out
    # while waiting for /force_setpoint"); a dropout over t_final never delivers the end
    params = load_params(os.path.join(CONFIG, 'paper_dt0p05.yaml'))
    with pytest.raises(InvalidParameterError, match='sampling = timer does not fit'):
        ros_run(with_overrides(params, {'sampling': 'timer'}), tmp_path)
    with pytest.raises(InvalidParameterError, match='drop the last sample'):
        ros_run(with_overrides(params, {'odom_dropout_start': 9.0,
                                        'odom_dropout_duration': 2.0}), tmp_path)
    assert not (tmp_path / 'bag').exists()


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
