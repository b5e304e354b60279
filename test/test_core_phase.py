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
The plants' phase machine (core.phase.PlantRun) on a fake steady clock: no rclpy, no sleeps.

Both plants' configurations go through the same transitions: waiting for ~/start, waiting for
a controller, running, finished, reset; lockstep's re-sends and time-out, realtime's stale
command and its catch-up off the grid.
"""

from dftc_ros.core.errors import InvalidParameterError, PreviewError
from dftc_ros.core.monitor import ERROR, OK, WARN
from dftc_ros.core.params import PLANT, ROTORPY_PLANT
from dftc_ros.core.phase import (
    CLOCK,
    FAIL,
    FINISHED,
    LATE,
    PlantRun,
    PUBLISH,
    RUNNING,
    RunSettings,
    STEP,
    WAITING_FOR_CONTROLLER,
    WAITING_FOR_START,
)
from dftc_ros.core.settings import PlantSettings, RotorpyPlantSettings
import numpy as np
import pytest

S = 1_000_000_000  # ns
DT = 10_000_000    # ns: Δt = 0.01 s, both plants' default
FORCE = np.array((1.0, 2.0, -3.0))


def lgvi(**settings):
    return RunSettings.of(PlantSettings(**settings))


def rotorpy(**settings):
    return RunSettings.of(RotorpyPlantSettings(**settings))


class Plant:
    """Does what the run asks, as a plant node does, on a fake steady clock; records it."""

    def __init__(self, settings, at=0.0):
        self.run, self.now = PlantRun(settings), round(at * S)
        self.sent, self.steps, self.failures = [], [], []   # (t_ns, with /clock), ...
        self.act(self.run.begin(self.now))

    def act(self, action):
        if action & PUBLISH:
            self.sent.append((self.run.t_ns, bool(action & CLOCK)))
        if action & FAIL:
            self.failures.append(self.run.failure)
        if action & STEP:
            self.steps.append((self.run.t_ns, self.run.target_ns, tuple(self.run.command)))
            self.act(self.run.stepped(self.now))
        return action

    def at(self, seconds):
        self.now = round(seconds * S)
        return self

    def timer(self, publishers=1):
        return self.act(self.run.on_timer(self.now, lambda: publishers))

    def tick(self):
        return self.act(self.run.tick(self.now))

    def command(self, stamp_ns, value=FORCE):
        return self.act(self.run.take(stamp_ns, np.asarray(value, dtype=float), self.now))

    def start(self):
        reply = self.run.start(self.now)
        self.act(reply.action)
        return reply

    def reset(self):
        reply = self.run.reset(self.now)
        self.act(reply.action)
        return reply


# -- lockstep -------------------------------------------------------------------------------
def test_lockstep_steps_once_on_the_answer_to_its_current_sample():
    plant = Plant(lgvi())
    assert plant.run.phase == RUNNING and plant.sent == [(0, True)]
    assert plant.command(DT) == 0                          # early: not the one it waits for
    assert plant.command(0) == STEP                        # the answer: one step, k = 1 out
    assert plant.steps == [(0, DT, tuple(FORCE))] and plant.sent[-1] == (DT, True)
    assert plant.command(0) == 0 and plant.run.k == 1      # a duplicate
    with pytest.raises(PreviewError, match='not on the'):
        plant.command(DT + DT // 2)                        # off the grid: the node warns
    assert plant.run.k == 1


def test_lockstep_sends_clock_with_every_n_th_step_and_every_re_sent_sample():
    plant = Plant(lgvi(clock_decimation=3, t_final=0.05))
    for k in range(5):
        plant.command(k * DT)
    assert plant.sent[1:] == [(DT, False), (2 * DT, False), (3 * DT, True), (4 * DT, False),
                              (5 * DT, True)]              # the last one always
    plant = Plant(lgvi(clock_decimation=3))
    plant.command(0)
    plant.at(0.3).timer()
    assert plant.sent[-1] == (DT, True)


def test_an_injected_odometry_dropout_publishes_nothing_in_its_window_and_flies_on():
    # issue 16: the fault of the ROS = offline parity test (odometry lost, then back);
    # lockstep steps a dropped sample at once with the last force held, as a realtime plant
    # holds it, since a controller sampling on odometry has nothing to answer
    plant = Plant(lgvi(odom_dropout_start=0.02, odom_dropout_duration=0.03, t_final=0.1))
    plant.command(0)
    plant.command(DT, value=(4.0, 5.0, 6.0))
    assert [t for t, _ in plant.sent] == [0, DT, 5 * DT]   # t_2, t_3, t_4 never sent
    assert [step[:2] for step in plant.steps] == [(k * DT, (k + 1) * DT) for k in range(5)]
    assert {step[2] for step in plant.steps[1:]} == {(4.0, 5.0, 6.0)}
    assert plant.run.k == 5 and plant.run.status == (OK, RUNNING)
    realtime = Plant(lgvi(mode='realtime', wait_for_controller=False, odom_dropout_start=0.01,
                          odom_dropout_duration=0.01))
    realtime.at(0.01).tick()
    assert realtime.run.dropping and realtime.run.status[0] == WARN
    assert 'dropping odometry' in realtime.run.status[1] and realtime.sent == [(0, True)]
    realtime.at(0.02).tick()
    assert not realtime.run.dropping and realtime.sent[-1] == (2 * DT, True)
    with pytest.raises(InvalidParameterError, match='odom_dropout_duration'):
        PlantSettings(odom_dropout_duration=-0.1)


def test_lockstep_re_sends_every_quarter_second_while_it_waits():
    plant = Plant(lgvi())
    plant.command(0)                                       # k = 1 out at t = 0 (steady)
    for t in (0.05, 0.10, 0.15, 0.20):
        assert plant.at(t).timer() == 0
    assert plant.at(0.25).timer() == PUBLISH | CLOCK and plant.sent[-1] == (DT, True)
    assert plant.at(0.30).timer() == 0                     # 0.25 s from that re-send
    assert plant.at(0.50).timer() == PUBLISH | CLOCK


def test_lockstep_alone_gives_up_after_force_timeout_saying_no_one_publishes():
    plant = Plant(lgvi(force_timeout=1.0))
    t = 0.0
    while not plant.failures:
        t += 0.05
        plant.at(t).timer(publishers=0)
    assert 1.0 < t <= 1.3
    assert plant.failures == [
        'no force_setpoint for t = 0.000000 s (step 0) within force_timeout = 1.0 s: no node '
        'publishes force_setpoint here (is fts_controller running, in this namespace and '
        'ROS_DOMAIN_ID?); stopping']


def test_a_controller_that_comes_is_given_the_whole_force_timeout():
    plant = Plant(rotorpy(mode='lockstep', force_timeout=1.0))
    assert plant.run.k == 1                                # [0, t_1) flown at once
    plant.at(0.9).timer(publishers=0)
    assert plant.at(1.8).timer(publishers=1) == PUBLISH | CLOCK   # came at 1.8 s: from then
    assert plant.at(2.7).timer(publishers=1) == PUBLISH | CLOCK
    assert plant.at(3.0).timer(publishers=1) == FAIL
    assert plant.failures[0].startswith('no accel_setpoint for t = 0.010000 s (step 1) within '
                                        'force_timeout = 1.0 s: 1 publisher(s) of '
                                        'accel_setpoint, none answered: is fts_controller on '
                                        'sampling:=timer')


def test_rotorpy_lockstep_flies_0_to_t1_at_hover_then_waits_at_every_tick():
    plant = Plant(rotorpy(mode='lockstep', t_final=0.03))
    assert plant.steps == [(0, DT, (0.0, 0.0, 0.0))]       # a = 0: the hover thrust
    assert plant.sent == [(0, True), (DT, True)]           # odometry of t_0, then of t_1
    assert plant.command(0) == 0                           # no tick at t_0: nothing answers it
    plant.command(DT)
    plant.command(2 * DT)
    assert plant.run.phase == FINISHED and plant.run.t_ns == 3 * DT


# -- the start of a run: ~/start, a controller ----------------------------------------------
CONFIGURATIONS = {
    'lgvi realtime': lambda **kw: lgvi(mode='realtime', **kw),
    'rotorpy realtime': lambda **kw: rotorpy(mode='realtime', **kw),
    'lgvi lockstep': lambda **kw: lgvi(mode='lockstep', **kw),
    'rotorpy lockstep': lambda **kw: rotorpy(mode='lockstep', **kw),
}


@pytest.mark.parametrize('plant_of', CONFIGURATIONS.values(), ids=CONFIGURATIONS)
@pytest.mark.parametrize('wait', [True, False])
def test_start_up_phase_is_the_same_for_both_plants(plant_of, wait):
    settings = plant_of(autostart=True, wait_for_controller=wait)
    plant = Plant(settings)
    waits = wait and not settings.lockstep       # lockstep always waits for its answer
    assert plant.run.phase == (WAITING_FOR_CONTROLLER if waits else RUNNING)


@pytest.mark.parametrize('plant_of', CONFIGURATIONS.values(), ids=CONFIGURATIONS)
@pytest.mark.parametrize('wait', [True, False])
def test_start_then_waits_for_a_controller_in_both_plants_alike(plant_of, wait):
    # issue 16, defect 3: with wait_for_controller, ~/start put lgvi_plant into running and
    # rotorpy_plant into waiting; now both wait, as their parameters say
    settings = plant_of(autostart=False, wait_for_controller=wait)
    plant = Plant(settings)
    assert plant.run.phase == WAITING_FOR_START
    assert plant.run.status == (OK, 'waiting for ~/start: publishing the initial state at '
                                    't = 0 s')
    assert plant.command(0) == 0 and not plant.steps       # no command moves it before ~/start
    assert plant.at(0.05).timer() & PUBLISH                # the initial state, every 0.05 s
    reply = plant.at(1.0).start()
    waits = wait and not settings.lockstep
    assert reply.success and plant.run.phase == (WAITING_FOR_CONTROLLER if waits else RUNNING)
    assert reply.message == f'started; now {plant.run.phase}'
    assert not plant.start().success and 'already started' in plant.start().message
    if waits:
        assert plant.at(1.05).timer() & PUBLISH and plant.run.t_ns == 0
        plant.at(1.1).command(0)                           # the answer to t = 0
        assert plant.run.phase == RUNNING


@pytest.mark.parametrize('name, table', [('lgvi_plant', PLANT), ('rotorpy_plant', ROTORPY_PLANT)])
def test_both_descriptions_say_that_start_waits_for_a_controller(name, table):
    text = table['wait_for_controller'].description
    assert 'after ~/start' in text and 'too' in text, (name, text)


def test_lgvi_realtime_waits_for_the_answer_to_t0_rotorpy_for_any_command():
    plant = Plant(lgvi(mode='realtime'))
    assert plant.tick() == 0 and not plant.steps           # waiting: no step
    assert plant.at(0.05).timer() == PUBLISH | CLOCK
    plant.command(DT)                                      # not stamped t = 0
    assert plant.run.phase == WAITING_FOR_CONTROLLER
    plant.command(0)
    assert plant.run.phase == RUNNING
    # rotorpy in realtime stamps on the node clock: any command is an answer
    plant = Plant(rotorpy(mode='realtime'), at=100.0)
    assert plant.at(100.05).timer() == PUBLISH             # no /clock in realtime
    assert plant.run.stamp(0, plant.now) == plant.now      # waiting: stamped now
    plant.at(100.1).command(123_456_789)
    assert plant.run.phase == RUNNING and plant.run.stamp(0, 0) == round(100.1 * S)


# -- realtime -------------------------------------------------------------------------------
@pytest.mark.parametrize('plant_of, policy, held', [
    (lambda **kw: lgvi(stale_force='zero', **kw), 'stale_force = zero', False),
    (lambda **kw: lgvi(stale_force='hold', **kw), 'stale_force = hold', True),
    (lambda **kw: rotorpy(stale_command='hover', **kw), 'stale_command = hover', False),
    (lambda **kw: rotorpy(stale_command='hold', **kw), 'stale_command = hold', True),
])
def test_realtime_applies_the_stale_policy_after_force_timeout_and_warns(plant_of, policy,
                                                                         held):
    plant = Plant(plant_of(mode='realtime', force_timeout=0.3, wait_for_controller=False))
    for i in range(1, 40):                   # the node's step timer (a gap is a stall)
        plant.at(i * 0.01).tick()
        if i == 10:
            plant.command(0)
    assert plant.steps[-1][2] == tuple(FORCE) and plant.run.status == (OK, RUNNING)
    plant.at(0.41).tick()
    assert plant.steps[-1][2] == (tuple(FORCE) if held else (0.0, 0.0, 0.0))
    level, message = plant.run.status
    assert level == WARN and message.endswith(f'applying {policy}')
    plant.at(0.5).tick()
    assert plant.run.status == (level, message)            # a stable message
    plant.at(0.6).command(0)
    assert plant.run.status == (OK, RUNNING) and not plant.run.stale


def test_lgvi_realtime_steps_by_dt_each_tick_and_finishes():
    plant = Plant(lgvi(mode='realtime', wait_for_controller=False, t_final=0.03))
    for t in (0.01, 0.02, 0.03, 0.04):
        plant.at(t).tick()
    assert [s[:2] for s in plant.steps] == [(0, DT), (DT, 2 * DT), (2 * DT, 3 * DT)]
    assert plant.run.phase == FINISHED


def test_rotorpy_realtime_integrates_whole_steps_to_the_clock_and_skips_a_stall():
    plant = Plant(rotorpy(mode='realtime', wait_for_controller=False, step=0.002, t_final=0.1),
                  at=10.0)
    assert plant.at(10.001).tick() == 0                    # less than a step due
    plant.at(10.0071).tick()
    assert plant.steps[-1][:2] == (0, 6_000_000)           # three whole steps of 2 ms
    assert plant.run.stamp(plant.run.t_ns, 0) == 10 * S + 6_000_000
    assert plant.run.status == (OK, RUNNING) and plant.run.real_time_factor == 1.0
    assert plant.at(12.0).tick() == STEP | LATE            # a stall of 2 s: one step, ahead
    assert plant.steps[-1][:2] == (6_000_000, 8_000_000)
    assert plant.run.stamp(plant.run.t_ns, 0) == 12 * S    # stamps follow the skip
    # issue 19: it says so, ERROR with its real-time factor, until it keeps up for 1 s
    level, message = plant.run.status
    assert level == ERROR and message.startswith('running behind real time')
    assert plant.run.real_time_factor == pytest.approx(0.008 / 2.0)
    plant.at(12.08).tick()
    assert plant.run.t_ns == 88_000_000 and plant.run.phase == RUNNING
    plant.at(12.1).tick()
    assert plant.run.phase == FINISHED and plant.run.t_ns == 108_000_000


def test_a_realtime_plant_behind_real_time_is_an_error_until_it_keeps_up_for_a_second():
    plant = Plant(rotorpy(mode='realtime', wait_for_controller=False, step=0.002), at=10.0)
    for i in range(1, 51):                                 # 0.5 s in real time
        plant.at(10.0 + i * 0.01).tick()
    assert plant.run.status == (OK, RUNNING)
    plant.at(10.8).tick()                                  # a 0.3 s stall: skipped ahead
    assert plant.run.status[0] == ERROR
    for i in range(1, 100):                                # 0.99 s of keeping up: still ERROR
        plant.at(10.8 + i * 0.01).tick()
    assert plant.run.status[0] == ERROR
    for i in range(100, 111):
        plant.at(10.8 + i * 0.01).tick()
    assert plant.run.status == (OK, RUNNING)
    skipped = 0.3 - 0.002
    assert plant.run.real_time_factor == pytest.approx(plant.run.t / (plant.run.t + skipped))


def test_a_realtime_plant_that_cannot_keep_real_time_halts_and_says_why():
    # issue 19: the README's realtime example beside one busy process a core ran at a
    # real-time factor of 0.31, skipping ahead every tick; the vehicle was lost 30 m off.
    # A stall is flown through (ERROR while behind, as above); a load is not: halted
    stalled = Plant(rotorpy(mode='realtime', wait_for_controller=False, step=0.002,
                            force_timeout=60.0), at=10.0)
    for i in range(1, 501):                                # 5 s in real time
        stalled.at(10.0 + i * 0.01).tick()
    stalled.at(15.6).tick()                                # a 0.6 s stall, then 2 s
    for i in range(1, 200):
        stalled.at(15.6 + i * 0.01).tick()
    stalled.at(19.6).tick()
    for i in range(1, 200):
        stalled.at(19.6 + i * 0.01).tick()
    assert stalled.run.phase == RUNNING and stalled.run.status == (OK, RUNNING)
    loaded = Plant(rotorpy(mode='realtime', wait_for_controller=False, step=0.002), at=10.0)
    i = 0
    while loaded.run.phase == RUNNING and i < 100:         # ticks 0.12 s apart: 2 ms each
        i += 1
        loaded.at(10.0 + i * 0.12).tick()
    assert loaded.run.phase == FINISHED and i == 5                 # 5 skips, 0.59 s
    level, message = loaded.run.status
    assert level == ERROR and message.startswith('halted: the machine cannot integrate')
    assert 'use mode lockstep' in message and '~/reset' in message
    assert loaded.run.real_time_factor < 0.75
    steps = len(loaded.steps)
    loaded.at(14.0).tick()
    assert len(loaded.steps) == steps and not loaded.run.listening   # held, deaf
    assert loaded.reset().success and loaded.run.phase == RUNNING
    assert loaded.run.status == (OK, RUNNING)


# -- the end of a run, and again ------------------------------------------------------------
@pytest.mark.parametrize('plant_of', CONFIGURATIONS.values(), ids=CONFIGURATIONS)
def test_a_finished_run_is_quiet_and_holds_until_reset(plant_of):
    settings = plant_of(t_final=0.02, wait_for_controller=False)
    plant = Plant(settings)
    for t in range(1, 200):
        plant.at(t * 0.01)
        plant.command(plant.run.t_ns) if settings.lockstep else plant.tick()
    assert plant.run.phase == FINISHED and not plant.run.listening
    assert plant.run.status == (OK, 'finished: holding the last state (~/reset runs again)')
    steps, sent = len(plant.steps), len(plant.sent)
    assert plant.command(plant.run.t_ns + 1) == 0          # off the grid: no warning either
    assert plant.command(plant.run.t_ns) == 0
    assert plant.tick() == 0 and plant.at(100.0).timer() == 0 and plant.at(200.0).timer() == 0
    assert (len(plant.steps), len(plant.sent)) == (steps, sent)
    reply = plant.start()
    assert not reply.success and '~/reset' in reply.message


@pytest.mark.parametrize('plant_of', CONFIGURATIONS.values(), ids=CONFIGURATIONS)
@pytest.mark.parametrize('autostart', [True, False])
def test_reset_long_after_the_end_flies_the_run_again(plant_of, autostart):
    settings = plant_of(t_final=0.02, wait_for_controller=False, autostart=autostart,
                        force_timeout=1.0)
    plant = Plant(settings)
    if not autostart:
        plant.start()
    for t in range(1, 10):
        plant.at(t * 0.01)
        plant.command(plant.run.t_ns) if settings.lockstep else plant.tick()
    assert plant.run.phase == FINISHED
    assert plant.start().message.endswith('~/reset to run again' if autostart else
                                          '~/reset to run again, then ~/start')
    reply = plant.at(1000.0).reset()                       # long after force_timeout
    assert reply.success and reply.message.startswith('reset to t = 0 s from finished at t = ')
    assert plant.run.phase == (RUNNING if autostart else WAITING_FOR_START)
    assert reply.message.endswith(f'now {plant.run.phase}')
    assert plant.run.listening and plant.sent[-1][0] == plant.run.t_ns
    if not autostart:
        assert plant.start().success
    # the time-out counts from the reset, not from the end
    assert plant.at(1000.3).timer() != FAIL and plant.at(1000.6).timer() != FAIL
    if settings.lockstep:
        assert plant.run.t_ns == (DT if settings.first_answered else 0)
        plant.command(plant.run.t_ns)
        plant.command(plant.run.t_ns)
    else:
        plant.at(1000.61).tick()                           # (a 0.61 s stall: skips ahead)
        assert plant.run.phase == RUNNING and not plant.run.stale   # counted from the reset
        plant.at(1000.62).tick()
        plant.at(1000.64).tick()
    assert plant.run.phase == FINISHED and not plant.failures


def test_reset_while_running_and_waiting():
    plant = Plant(lgvi())
    plant.command(0)
    reply = plant.at(0.5).reset()
    assert reply.message == 'reset to t = 0 s from running at t = 0.010000 s; now running'
    assert plant.run.k == 0 and plant.sent[-1] == (0, True)
    plant = Plant(lgvi(autostart=False))
    assert plant.reset().message.endswith('now waiting for ~/start')


def test_a_new_t_final_applies_to_the_run_in_progress():
    plant = Plant(lgvi(t_final=0.0))
    for k in range(3):
        plant.command(k * DT)
    plant.run.settings = lgvi(t_final=0.04)                # a parameter change, as the node
    plant.command(3 * DT)
    assert plant.run.phase == FINISHED and plant.run.k == 4
    assert plant.sent[-1] == (4 * DT, True)                # the last sample, with /clock
