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

"""The controller loop flown through stream models in-process: latency, losses, late bursts."""

from dftc_ros.core.flight import fly_stream, Stream
from dftc_ros.core.monitor import ERROR
from dftc_ros.core.simulate import run_scenario, Scenario
from dftc_ros.sim.cases import case_params
import numpy as np
import pytest

PAPER = case_params('paper_dt0p01.yaml')


def controller(sampling='odometry', **changes):
    return PAPER['fts_controller'].changed({'sampling': sampling, **changes}, running=False)


def fly(stream=Stream(), t_final=5.0, **changes):
    return fly_stream(controller(**changes), PAPER['lgvi_plant'], PAPER['trajectory_publisher'],
                      stream, t_final)


@pytest.mark.parametrize('sampling', ['odometry', 'timer'])
def test_on_time_the_loop_flies_the_offline_run_bit_for_bit(sampling):
    # the node's decisions (screening, pending, ticks, status) change no number of the law
    run = run_scenario(Scenario(PAPER['lgvi_plant'], PAPER['fts_controller'],
                                PAPER['trajectory_publisher']))
    flight = fly(sampling=sampling)
    np.testing.assert_array_equal(flight.position, run.position)
    assert {code for _, _, code in flight.statuses} == {'waiting', 'tracking'}


@pytest.mark.parametrize('latency', [0.02, 0.05, 0.1, 0.2])
def test_timer_sampling_rolls_late_odometry_forward_over_the_commands_sent(latency):
    # issue 19: odometry D old used as if current costs the law its exactness; rolled forward
    # over the commands sent since its stamp it costs only the model's ½aΔt² per step
    rolled = fly(Stream(latency=latency), sampling='timer')
    as_if_current = fly(Stream(latency=latency), sampling='odometry')
    assert not rolled.diverged
    assert rolled.rms_error(after=2.0) < 0.006
    gain = {0.02: 1, 0.05: 4, 0.1: 10, 0.2: 10}[latency]
    assert rolled.rms_error(after=2.0) < as_if_current.rms_error(after=2.0) / gain


def test_odometry_lost_for_0_7_s_is_the_failsafe_then_the_law_again():
    flight = fly(Stream(latency=0.01, lost=((2.0, 2.7),)), sampling='timer')
    failsafe = [t for t, kind, _ in flight.commands if kind == 'failsafe']
    assert failsafe and 2.0 < failsafe[0] < 2.5 and failsafe[-1] < 2.75
    levels = [(level, code) for t, level, code in flight.statuses if 2.0 < t < 2.75]
    assert (ERROR, 'prediction_limit') in levels
    assert flight.statuses[-1][1] != ERROR and flight.rms_error(after=4.0) < 0.002
    stamps = [stamp for _, kind, stamp in flight.commands if kind != 'repeat']
    assert len(stamps) == len(set(stamps))                    # one stamp, one force


def test_a_burst_of_odometry_0_9_s_late_costs_centimetres_not_metres():
    # issue 19: 0.7 s of odometry 0.5-0.9 s late on a loaded machine; refused beyond
    # max_prediction, the failsafe holds, the law takes over when odometry is on time again
    # (order kept: the samples after the burst queue behind it). On a hover point.
    hover = PAPER['trajectory_publisher'].changed({'type': 'hover', 'centre': (1.0, 0.0, 0.0)})
    flight = fly_stream(controller('timer'), PAPER['lgvi_plant'], hover,
                        Stream(latency=0.01, late=((2.0, 2.7, 0.9),)), 6.0)
    assert any(kind == 'failsafe' for _, kind, _ in flight.commands)
    assert not flight.diverged
    assert flight.position_error[flight.t > 2.0].max() < 0.1
    assert flight.rms_error(after=5.0) < 0.002


def test_jitter_is_deterministic_by_seed():
    a = fly(Stream(latency=0.005, jitter=0.004, seed=3), sampling='timer', t_final=1.0)
    b = fly(Stream(latency=0.005, jitter=0.004, seed=3), sampling='timer', t_final=1.0)
    np.testing.assert_array_equal(a.position, b.position)


@pytest.mark.parametrize('sampling', ['odometry', 'timer'])
def test_a_healthy_flight_off_the_model_reads_ok(sampling):
    # issue 19: a vehicle 2.5 % heavier than the controller's model, odometry with 2 ms of
    # jitter: 𝒱 rises now and then by what the model error carries into l_k. That is no news
    # while the error stays within prediction_tolerance (it was WARN half of the time)
    flight = fly(Stream(jitter=0.002, seed=1), sampling=sampling, mass=4.1)
    after = [level for t, level, _ in flight.answers if t >= 2.0]
    assert sum(level == 0 for level in after) >= 0.99 * len(after)
    # on the model itself a rise is never explained: it stays a WARN (test_core_controller)


def test_a_model_error_beyond_prediction_tolerance_is_a_warning():
    flight = fly(sampling='odometry', mass=6.0, prediction_tolerance=1e-4)
    assert 'prediction' in {code for _, _, code in flight.answers}


ROTORPY = case_params('rotorpy_helix.yaml')
#: issue 19's targets on the helix at Δt = 0.01 s (RMS of ‖b̃‖ over its second 5 s, m) at a
#: constant latency (s); 200 ms: measured 124 mm with the default limits (2 x the weight,
#: 45°), 103 mm without them, 74 mm at p = 1.12 (docs/model.md "Late odometry on rotorpy")
ROTORPY_TARGETS = {0.02: 0.015, 0.05: 0.020, 0.1: 0.030, 0.2: 0.130}


@pytest.mark.parametrize('latency', sorted(ROTORPY_TARGETS))
def test_rotorpy_helix_flies_through_late_odometry_rolled_forward(latency):
    # issue 19: the law fed rotorpy's state D s old as if current strayed 49.6 / 145 / 1,889 mm
    # and diverged at D = 20 / 50 / 100 / 200 ms; the loop rolls the odometry forward over the
    # commands sent since its stamp (timer sampling, the config's own), in-process
    quadrotor = pytest.importorskip('dftc_ros.sim.quadrotor')
    plant = ROTORPY['rotorpy_plant']
    quad = quadrotor.Quadrotor(plant.vehicle, plant.step, None, plant.t_final,
                               plant.initial_position, plant.initial_velocity)
    flight = fly_stream(ROTORPY['fts_controller'], quadrotor.QuadrotorPlant(quad),
                        ROTORPY['trajectory_publisher'], Stream(latency=latency), plant.t_final)
    assert not flight.diverged and flight.t[-1] == pytest.approx(plant.t_final)
    assert flight.rms_error(after=plant.t_final / 2) <= ROTORPY_TARGETS[latency]
    assert not [c for _, c, _ in flight.commands if c == 'failsafe']
    if latency <= 0.05:   # a healthy flight reads OK (issue 19: ≥ 99 % of its statuses)
        after = [level for t, level, _ in flight.answers if t >= 2.0]
        assert sum(level == 0 for level in after) >= 0.99 * len(after)
