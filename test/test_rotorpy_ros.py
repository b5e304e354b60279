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
import signal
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
from std_msgs.msg import Float64MultiArray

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
    on_grid = [m for m in tilted if (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
               % dt_ns == 0 and m.header.stamp.sec * 10**9 + m.header.stamp.nanosec > 0]
    assert len(on_grid) > 100
    m = on_grid[len(on_grid) // 2]
    k = (m.header.stamp.sec * 10**9 + m.header.stamp.nanosec) // dt_ns
    o, v = m.pose.pose.orientation, m.twist.twist.linear
    world = rotate(np.array((o.x, o.y, o.z, o.w)), np.array((v.x, v.y, v.z)))
    np.testing.assert_allclose(world, ros.velocity[k - 1], atol=1e-12)  # the run's k = 1 ...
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


def test_rotorpy_mistakes_are_refused_before_anything_flies(capsys):
    from dftc_ros.core.settings import RotorpyPlantSettings
    from dftc_ros.sim import bringup, cli
    with pytest.raises(InvalidParameterError, match="'body_frame' = 'odom' is the world frame"):
        RotorpyPlantSettings(body_frame='odom')
    params = rotorpy_params(dt=0.5, t_final=2.0)
    with pytest.raises(InvalidParameterError, match='must be below fts_controller.odom_timeout'):
        rotorpy_scenario(params)
    assert cli.main(['--sweep', '--plant', 'rotorpy', '--out', 'unused']) == 2
    assert "--sweep is the paper's point mass" in capsys.readouterr().err
    # the bring-up's rotorpy flies a 0.5 kg vehicle: a 4 kg controller model is refused,
    # unless --set gives it the vehicle's mass
    assert bringup.main(['--plant', 'rotorpy', '--params-file', 'enu_helix.yaml']) == 2
    assert "fts_controller.mass = 4 kg is not the hummingbird's 0.5 kg" in \
        capsys.readouterr().err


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
    # a run without an end keeps its memory flat: what lies far behind is dropped
    endless = WindSeries(wind)
    for j in range(20_000):                               # 40 s
        endless.at(j * 0.002)
    assert len(endless.values) <= 2 * WindSeries.KEEP + WindSeries.STRETCH
    np.testing.assert_array_equal(endless.at(19_999 * 0.002), wind.series(40.0)[19_999])
    with pytest.raises(ValueError, match='was dropped'):
        endless.at(1.0)


@pytest.mark.ros
def test_rotorpy_in_realtime_next_to_a_controller_on_the_wall_clock(probe, launch):
    # what a user runs by hand: the plant in realtime, odometry stamped with the wall clock
    # at 100 Hz; the controller on its own 100 Hz timer; a hover setpoint at the start
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from geometry_msgs.msg import Vector3Stamped
    from nav_msgs.msg import Odometry
    # (rotorpy at 5 ms steps: a third of a core instead of three quarters, on a shared
    # two-core machine where a starved realtime plant skips ahead)
    launch('rotorpy_plant', '-p', 'odom_rate:=100.0', '-p', 'initial_position:=[0.0,0.0,1.0]',
           '-p', 'step:=0.005')
    # the default thrust limit, 2 x the weight: with rotorpy's 50.13 N (10 x) a controller
    # starved of odometry on a loaded machine once climbed 1.4 m in 3 s (issue 19's load item)
    launch('fts_controller', '-p', 'sampling:=timer', '-p', 'mass:=0.5')
    launch('trajectory_publisher', '-p', 'type:=hover', '-p', 'centre:=[0.0,0.0,1.0]')
    odom_sub, odom = probe.collect(Odometry, 'odom')
    accel_sub, accel = probe.collect(Vector3Stamped, 'accel_setpoint')
    cert_sub, certificates = probe.collect(Float64MultiArray, 'certificate')
    _, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
    probe.matched(odom_sub, accel_sub, cert_sub, timeout=30.0)
    # the law's answers (a failsafe's hover would count as setpoints, not as certificates)
    wait_until(lambda: len(certificates) > 300, 60.0, '300 answers of the law')
    with probe.lock:
        last = odom[-1]
        answers = list(accel)
    stamp = last.header.stamp.sec + last.header.stamp.nanosec * 1e-9
    assert abs(stamp - time.time()) < 1.0                 # stamped with the wall clock
    position = last.pose.pose.position
    # held near its setpoint (how near depends on how starved the processes were: the
    # precise tracking is the lockstep tests' to check, deterministic)
    assert np.linalg.norm((position.x, position.y, position.z - 1.0)) < 0.3
    values = np.array([(a.vector.x, a.vector.y, a.vector.z) for a in answers])
    assert np.isfinite(values).all()
    plant = [s for d in diagnostics for s in d.status if 'rotorpy' in s.name]
    # running; or, on a machine too busy for real time, saying so (its ERROR, issue 19)
    assert plant and (plant[-1].message == 'running'
                      or plant[-1].message.startswith('running behind real time'))
    controller = [s for d in diagnostics for s in d.status if 'FTS law' in s.name]
    assert controller and controller[-1].level != DiagnosticStatus.ERROR, controller[-1].message


@pytest.mark.ros
def test_a_realtime_plant_frozen_for_a_while_says_it_fell_behind_real_time(probe, launch,
                                                                           fault_matrix):
    # issue 19: a realtime plant that cannot keep real time (here: stopped by SIGSTOP for
    # 0.6 s, as a starved process is) skips ahead rather than integrate one long step, and
    # says so: ERROR with its real-time factor, OK again once it has kept up for 1 s
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    plant = launch('rotorpy_plant', '-p', 'wait_for_controller:=false', '-p', 'step:=0.005',
                   '-p', 'initial_position:=[0.0,0.0,1.0]')
    _, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')

    def statuses():
        return [s for d in list(diagnostics) for s in d.status if 'rotorpy' in s.name]
    wait_until(lambda: [s for s in statuses() if s.message == 'running'], 30, 'running')
    os.kill(plant.proc.pid, signal.SIGSTOP)
    time.sleep(0.6)                                   # the stall itself is the subject here
    os.kill(plant.proc.pid, signal.SIGCONT)
    resumed = time.monotonic()
    behind = wait_until(lambda: [s for s in statuses()
                                 if s.level == DiagnosticStatus.ERROR], 10, 'the ERROR')[0]
    detected = time.monotonic() - resumed
    assert behind.message.startswith('running behind real time: the machine cannot integrate')
    factor = float({v.key: v.value for v in behind.values}['real_time_factor'])
    assert 0.0 < factor < 1.0
    count = len(statuses())
    wait_until(lambda: [s for s in statuses()[count:] if s.message == 'running'], 10,
               'running in real time again')
    fault_matrix.add('timing', 'realtime rotorpy_plant frozen 0.6 s (SIGSTOP), as a starved '
                     'process is', detected, 'it skips ahead, never one long step: ERROR '
                     '"running behind real time ..." with real_time_factor '
                     f'{factor:.2f}; OK again once it has kept up for 1 s')


@pytest.mark.ros
def test_rotorpy_lockstep_waits_paused_then_flies_again_after_a_reset(probe, launch):
    # held at t = 0 until ~/start the simulation is paused, not lost: no failsafe; after
    # t_final, ~/reset puts the clock back to 0 and the controller flies the run again
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from nav_msgs.msg import Odometry
    from std_srvs.srv import Trigger
    sim = ['-p', 'use_sim_time:=true']
    launch('rotorpy_plant', '--params-file', ROTORPY, '-p', 'autostart:=false',
           '-p', 't_final:=0.5')
    launch('fts_controller', '--params-file', ROTORPY, *sim)
    launch('trajectory_publisher', '--params-file', ROTORPY, *sim)
    odom_sub, odom = probe.collect(Odometry, 'odom')
    _, certificates = probe.collect(Float64MultiArray, 'certificate')
    _, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
    probe.matched(odom_sub, timeout=30.0)
    start = probe.node.create_client(Trigger, '/rotorpy_plant/start')
    reset = probe.node.create_client(Trigger, '/rotorpy_plant/reset')
    assert start.wait_for_service(timeout_sec=20) and reset.wait_for_service(timeout_sec=20)
    time.sleep(1.5)                                   # three odom_timeout at t = 0
    errors = [s.message for d in list(diagnostics) for s in d.status
              if 'FTS law' in s.name and s.level == DiagnosticStatus.ERROR]
    assert not errors, errors[:1]

    def t_of(c):
        return round(c.data[0], 6)
    start.call_async(Trigger.Request())
    wait_until(lambda: any(t_of(c) == 0.5 for c in list(certificates)), 30, 'the run to t_final')
    count = len(certificates)
    done = reset.call_async(Trigger.Request())
    wait_until(lambda: done.done(), 10, 'the reset')
    start.call_async(Trigger.Request())               # autostart false: ~/start again
    wait_until(lambda: any(t_of(c) == 0.5 for c in list(certificates)[count:]), 30,
               'the run flown again after ~/reset')
    again = [t_of(c) for c in list(certificates)[count:]]
    assert again[0] == 0.01 and len(again) == len(set(again)) == 50   # t_1 ... t_50, once each
