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

"""Issue 18 on rotorpy's hummingbird: the default limits keep it flying, the gains per second."""

from dataclasses import replace
import math

from dftc_ros.core.settings import ControllerSettings, RotorpyPlantSettings
from dftc_ros.sim.cases import case_params
from dftc_ros.sim.quadrotor import CASES, fly, FTSController, GRAVITY, rotorpy_run, ShapedStep
from dftc_ros.sim.rotorpy_vehicle import PlantVehicle
import numpy as np
import pytest

WEIGHT = 0.5 * 9.81  # N, the hummingbird's


def commanded_tilt(force) -> np.ndarray:
    """Angle of each F_k from up (z), deg."""
    force = np.asarray(force).reshape(-1, 3)
    return np.degrees(np.arccos(np.clip(force[:, 2] / np.linalg.norm(force, axis=1), -1, 1)))


@pytest.mark.parametrize('dt, max_tilt', [(0.01, None), (0.05, None), (0.01, 35.0)])
def test_the_setpoint_step_asks_for_at_most_twice_the_weight_within_the_tilt(dt, max_tilt):
    # hover_step: 1 m in x and 0.5 m in z at t = 1 s. On the old defaults the law asked for
    # 50.1 N (10.2 x the weight, the rotors' all) pointing 116 deg from up, and any tilt
    # limit made F = 0: rotorpy stopped on "Found zero norm quaternions"
    settings = ControllerSettings() if max_tilt is None else ControllerSettings(
        max_tilt=max_tilt)
    flight = fly(FTSController('fts', settings), replace(CASES['hover_step'], t_final=4.0), dt)
    tilts = flight.series['tilt']
    assert not flight.diverged, flight.reason
    assert flight.max_thrust <= 2.0 * WEIGHT * (1 + 1e-12)
    limit = max_tilt or 45.0
    assert commanded_tilt(flight.series['force']).max() <= limit + 1e-9
    assert max(tilts) < limit                    # the vehicle's own tilt lags the command
    assert flight.series['force'][:, 2].min() >= 0.1 * WEIGHT * (1 - 1e-12)
    assert flight.series['error'][-1] < 0.02     # 1.12 m away at the jump


def test_the_shaped_step_asks_for_little_and_settles_within_1_cm_in_3_s():
    # part 3: the same 1 m + 0.5 m step on a minimum-jerk path within 3 m/s², 10 m/s³
    # (T = 1.89 s): no limit is reached, so the law's certificate holds all the way, and it
    # settles within 1 cm of the new setpoint 2.07 s after the step (SE3Control: 3.6 s)
    case = CASES['hover_step_shaped']
    assert case.trajectory.duration == pytest.approx(1.886, abs=1e-3)
    flight = fly(FTSController('fts', ControllerSettings()), case, 0.01)
    assert not flight.diverged and not flight.series['saturated'].any()
    assert flight.max_thrust < 1.2 * WEIGHT
    assert commanded_tilt(flight.series['force']).max() < 30.0
    away = np.linalg.norm(flight.series['position'] - (1.0, 0.0, 0.5), axis=1)
    assert away[flight.series['t'] >= 1.0 + 3.0].max() < 0.01


def test_the_shaped_step_is_rest_to_rest_within_its_limits():
    step = ShapedStep((0.0, 0.0, 0.0), (3.0, 4.0, 0.0), 2.0, 2.0, 50.0)
    T = step.duration                              # the acceleration binds: √(5.77·5/2)
    assert T == pytest.approx(math.sqrt(5.7735 * 5.0 / 2.0))
    times = np.linspace(0.0, 2.0 + T + 1.0, 4001)
    points = [step.sample(t) for t in times]
    acceleration = np.array([np.linalg.norm(p.acceleration) for p in points])
    assert acceleration.max() <= 2.0 * (1 + 1e-4)
    position = np.array([p.position for p in points])
    np.testing.assert_allclose(position[0], 0.0)
    np.testing.assert_allclose(position[-1], (3.0, 4.0, 0.0))
    velocity = np.array([p.velocity for p in points])
    np.testing.assert_allclose(np.gradient(position[:, 0], times), velocity[:, 0], atol=2e-3)
    assert np.linalg.norm(step.sample(2.0).velocity) == 0.0
    assert np.linalg.norm(step.sample(2.0 + T).velocity) < 1e-12     # at rest at both ends


def test_a_start_off_the_tracks_velocity_stays_within_the_default_tilt():
    # at rest at the helix's start, where it moves at 1.3 m/s, Δt = 0.05 s: on the old
    # defaults the vehicle leaned 58.7 deg (the law asked for 60 deg, 10 x the weight)
    case = replace(CASES['helix'], t_final=5.0, initial_position=(0.0, 0.6, 0.0))
    flight = fly(FTSController('fts', ControllerSettings()), case, 0.05)
    tilts = flight.series['tilt']
    assert not flight.diverged
    assert max(tilts) < 46.0 and commanded_tilt(flight.series['force']).max() <= 45.0 + 1e-9
    assert flight.series['error'].max() < 0.3
    assert flight.rms_error < 0.03


def test_changing_only_dt_of_the_bundled_rotorpy_case_keeps_tracking():
    # the config trap: config/rotorpy_helix.yaml gave the raw β = 0.01, κ = 0.009, right at
    # its own Δt = 0.01 s only (0.7-1.7 m of error at 2 ms and at 50-100 ms); its gains are
    # now per second
    run, flight = rotorpy_run(case_params('rotorpy_helix.yaml', dt=0.005))
    assert not flight.diverged
    assert flight.rms_error <= 0.010


@pytest.mark.parametrize('command, why', [
    (GRAVITY, 'asks for no thrust'), (np.array([np.nan, 0.0, 0.0]), 'is not finite')])
def test_the_plant_refuses_a_command_rotorpy_cannot_fly_and_holds_the_last_good(command, why):
    # before: rotorpy's "Found zero norm quaternions" (a = g, F = 0) lost the vehicle
    vehicle = PlantVehicle(RotorpyPlantSettings(initial_position=(0.0, 0.0, 1.0)))
    vehicle.last_odom_ns = 0
    vehicle.fly(np.zeros(3), 0, 10_000_000, lambda ns: None)
    assert vehicle.refusal is None
    vehicle.fly(command, 10_000_000, 500_000_000, lambda ns: None)
    assert why in vehicle.refusal and 'flying hover a = [0.0, 0.0, 0.0]' in vehicle.refusal
    assert 'since t = 0.010 s' in vehicle.refusal
    state = vehicle.quad.state
    np.testing.assert_allclose(state.position, (0.0, 0.0, 1.0), atol=1e-6)   # it hovered
    vehicle.fly(np.array([0.5, 0.0, 0.0]), 500_000_000, 510_000_000, lambda ns: None)
    assert vehicle.refusal is None
    vehicle.fly(command, 510_000_000, 520_000_000, lambda ns: None)
    assert 'the last good one a = [0.5, 0.0, 0.0]' in vehicle.refusal
