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

"""rotorpy's quadrotor through ROS: rotorpy_plant + fts_controller on its timer = offline."""

import os
import time

from conftest import CONFIG, wait_until
from dftc_ros.config import load_params, with_overrides
from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.timing import dt_nanoseconds
from dftc_ros.ros.conversions import rotate
from dftc_ros.sim.orchestrate import ros_run
from dftc_ros.sim.quadrotor import rotorpy_run, rotorpy_scenario, Wind, WindSeries
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest

ROTORPY = os.path.join(CONFIG, 'rotorpy_helix.yaml')


def rotorpy_params(**overrides):
    return with_overrides(load_params(ROTORPY), overrides)


@pytest.mark.ros
def test_rotorpy_flying_the_force_setpoint_in_wind_equals_the_offline_run(tmp_path):
    # command: force: the plant takes F and makes a = F/m + g with the vehicle's mass; in
    # Dryden gusts by the plant's parameters, the same gust as offline
    params = rotorpy_params(t_final=1.0, command='force', wind='dryden',
                            wind_velocity=[2.0, 0.0, 0.0], wind_seed=4)
    ros = ros_run(params, tmp_path, quiet=True, timeout=120, plant='rotorpy_plant')
    ref, _ = rotorpy_run(params)
    calm, _ = rotorpy_run(rotorpy_params(t_final=1.0))
    assert np.max(np.abs(ref.position - calm.position)) > 1e-3     # the wind blew
    assert ros.t.shape == ref.t.shape == (100,)
    assert np.max(np.abs(ros.position - ref.position)) <= 1e-9
    assert np.max(np.abs(ros.force - ref.force)) <= 1e-9


@pytest.mark.ros
def test_rotorpy_through_ros_equals_the_offline_run(tmp_path):
    # lockstep: the plant publishes odometry at 500 Hz with its own stamps, /clock at the
    # ticks; the controller samples on its timer under /clock from the odometry it predicts
    # to t_k (here stamped t_k: the prediction is exact), so the run is deterministic
    params = rotorpy_params(t_final=3.0)
    ros = ros_run(params, tmp_path, quiet=True, timeout=120, plant='rotorpy_plant')
    ref, flight = rotorpy_run(params)
    assert not flight.diverged
    assert ros.t.shape == ref.t.shape == (300,)          # k = 1 ... 300: the first tick is t_1
    assert ros.t[0] == pytest.approx(0.01)
    assert np.max(np.abs(ros.position - ref.position)) <= 1e-9
    assert np.max(np.abs(ros.velocity - ref.velocity)) <= 1e-9
    assert np.max(np.abs(ros.force - ref.force)) <= 1e-9
    np.testing.assert_allclose(ros.lyapunov, ref.lyapunov, rtol=1e-6, atol=1e-18)
    # it flies the helix: from 1 m away to within 1 cm by the last half second
    error = np.linalg.norm(ros.position_error, axis=1)
    assert error[0] > 0.5 and error[-50:].max() < 0.01

    # the bag, read by a reader this project does not write with: odometry at the plant's
    # own rate and stamps (off the controller's grid), the attitude, a body-frame twist
    dt_ns = dt_nanoseconds(0.01)
    odometry = []
    with open(next((tmp_path / 'bag').glob('*.mcap')), 'rb') as f:
        for _, channel, message, msg in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=['/odom']):
            odometry.append(msg)
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in odometry])
    assert len(odometry) >= 5 * 300                       # 500 Hz over 3 s
    assert np.count_nonzero(stamps % dt_ns) > len(stamps) / 2
    assert {m.child_frame_id for m in odometry} == {'base_link'}
    tilted = [m for m in odometry if abs(m.pose.pose.orientation.w) < 0.999]
    assert tilted, 'the quadrotor never tilted: the attitude is not published'
    m = tilted[-1]
    o, v = m.pose.pose.orientation, m.twist.twist.linear
    world = rotate(np.array((o.x, o.y, o.z, o.w)), np.array((v.x, v.y, v.z)))
    k = int(round(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9) / 0.01)
    if 1 <= k <= 300 and (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) % dt_ns == 0:
        np.testing.assert_allclose(world, ros.velocity[k - 1], atol=1e-12)
    assert np.linalg.norm(world - (v.x, v.y, v.z)) > 1e-6   # not the world-frame velocity


def test_a_rotorpy_scenario_that_does_not_fit_is_refused_naming_the_setting():
    params = rotorpy_params()
    with pytest.raises(InvalidParameterError, match='sampling must be timer'):
        rotorpy_scenario(dict(params, fts_controller=params['fts_controller'].changed(
            {'sampling': 'odometry'}, running=False)))
    with pytest.raises(InvalidParameterError, match="not the hummingbird's 0.5 kg"):
        rotorpy_scenario(dict(params, fts_controller=params['fts_controller'].changed(
            {'mass': 4.0}, running=False)))
    with pytest.raises(InvalidParameterError, match='disagree on dt'):
        rotorpy_scenario(dict(params, rotorpy_plant=params['rotorpy_plant'].changed(
            {'dt': 0.02}, running=False)))


def test_the_dryden_wind_is_the_same_however_it_is_drawn():
    # the node draws its gusts stretch by stretch (a run may have no end): the same series
    # as drawn at once, and numpy's global generator left as it was
    wind = Wind('dryden', (1.0, 0.0, 0.0), (200.0, 200.0, 50.0), 2.0, seed=3)
    np.random.seed(7)
    before = np.random.get_state()[1].copy()
    whole = wind.series(12.0)
    pieces = WindSeries(wind)
    pieces.STRETCH = 700
    np.testing.assert_array_equal(np.array([pieces.at(j * 0.002) for j in range(len(whole))]),
                                  whole)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


@pytest.mark.ros
def test_rotorpy_in_realtime_next_to_a_controller_on_the_wall_clock(probe, launch):
    # what a user runs by hand: the plant in realtime, odometry stamped with the wall clock
    # at 100 Hz; the controller on its own 100 Hz timer; a hover setpoint at the start
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped
    from nav_msgs.msg import Odometry
    launch('rotorpy_plant', '-p', 'odom_rate:=100.0', '-p', 'initial_position:=[0.0,0.0,1.0]')
    launch('fts_controller', '-p', 'sampling:=timer', '-p', 'mass:=0.5',
           '-p', 'max_thrust:=50.13')
    launch('trajectory_publisher', '-p', 'type:=hover', '-p', 'centre:=[0.0,0.0,1.0]')
    odom_sub, odom = probe.collect(Odometry, 'odom')
    accel_sub, accel = probe.collect(Vector3Stamped, 'accel_setpoint')
    _, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
    probe.matched(odom_sub, accel_sub, timeout=30.0)
    wait_until(lambda: len(accel) > 300, 60.0, '300 acceleration setpoints')
    with probe.lock:
        last = odom[-1]
        answers = list(accel)
    stamp = last.header.stamp.sec + last.header.stamp.nanosec * 1e-9
    assert abs(stamp - time.time()) < 1.0                 # stamped with the wall clock
    position = last.pose.pose.position
    assert np.linalg.norm((position.x, position.y, position.z - 1.0)) < 0.05
    values = np.array([(a.vector.x, a.vector.y, a.vector.z) for a in answers])
    assert np.isfinite(values).all()
    plant = [s for d in diagnostics for s in d.status if 'rotorpy' in s.name]
    assert plant and plant[-1].message == 'running'
