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

"""The controller loop in-process on fake clocks: what fts_controller answers, and when."""

import dataclasses

from dftc_ros.core.controller import ControllerLoop
from dftc_ros.core.laws import law_from
from dftc_ros.core.model import State
from dftc_ros.core.monitor import CertificateMonitor, ERROR, OK, WARN
from dftc_ros.core.plant import plant_from
from dftc_ros.core.settings import ControllerSettings, PlantSettings
from dftc_ros.core.trajectory import Helix, Hover, ReferencePoint
import numpy as np
import pytest

MS = 1_000_000  # ns


class Bench:
    """A controller loop, a helix and an LGVI plant in lockstep, on fake clocks (ns)."""

    def __init__(self, **changes):
        self.settings = ControllerSettings(**changes)
        self.law = law_from(self.settings)
        self.loop = ControllerLoop(self.settings, self.law)
        self.dt_ns = self.loop.dt_ns
        self.plant, self.state = plant_from(PlantSettings(dt=self.settings.dt))
        self.helix = Helix()
        self.steady = 0          # the steady clock, ns
        self.node = 0            # the node clock (sim time), ns
        self.out = []            # every command, in order

    def window(self, k: int, n: int = 50) -> dict:
        return {(k + i) * self.dt_ns: self.helix.sample((k + i) * self.settings.dt)
                for i in range(n)}

    def send_reference(self, k: int) -> list:
        return self.keep(self.loop.reference('odom', self.window(k), self.node, self.steady))

    def send_odometry(self, k: int, state: State | None = None) -> list:
        self.node = k * self.dt_ns
        return self.keep(self.loop.odometry(k * self.dt_ns, 'odom', state or self.state,
                                            self.node, self.steady))

    def watch(self, looks: int = 1, every: int = 10 * MS) -> list:
        commands = []
        for _ in range(looks):
            self.steady += every
            commands += self.keep(self.loop.watch(self.node, self.steady))
        return commands

    def wait(self, seconds: float, resend: int) -> list:
        """Watchdog looks 10 ms apart while the plant re-sends sample ``resend`` every 0.25 s."""
        commands = []
        for look in range(1, round(seconds / 0.01) + 1):
            if look % 25 == 0:
                commands += self.send_odometry(resend)
            commands += self.watch()
        return commands

    def keep(self, commands: list) -> list:
        self.out += commands
        return commands

    def step(self, command) -> None:
        b, v = self.plant.advance(self.state.position, self.state.velocity, command.force,
                                  command.stamp * 1e-9)
        self.state = State(b, v)

    def fly(self, k0: int, k1: int, reference: bool = True) -> None:
        """Lockstep samples k0 ... k1-1: reference window, odometry, the answer applied."""
        for k in range(k0, k1):
            self.steady += MS
            if reference:
                self.send_reference(k)
            answers = self.send_odometry(k)
            assert [c.stamp for c in answers] == [k * self.dt_ns], k
            self.step(answers[-1])


def test_an_answer_is_the_law_at_the_sample_with_its_preview():
    bench = Bench()
    bench.send_reference(0)
    [command] = bench.send_odometry(0)
    expected = bench.law.force(bench.state.position, bench.state.velocity,
                               bench.helix.preview(0, bench.settings.dt, 3))
    assert command.kind == 'law' and command.stamp == 0
    np.testing.assert_array_equal(command.force, expected.force)
    assert bench.loop.status.code == 'tracking'


def test_odometry_waits_for_its_reference_and_is_answered_when_it_comes():
    bench = Bench()
    assert bench.send_odometry(0) == []
    [command] = bench.send_reference(0)
    assert command.kind == 'law' and command.stamp == 0


def test_a_re_sent_sample_gets_the_same_answer_and_another_state_is_refused():
    bench = Bench()
    bench.send_reference(0)
    [first] = bench.send_odometry(0)
    [again] = bench.send_odometry(0)
    assert again.kind == 'repeat' and again.stamp == 0
    np.testing.assert_array_equal(again.force, first.force)
    moved = State(bench.state.position + 1.0, bench.state.velocity)
    assert bench.send_odometry(0, moved) == []
    assert bench.loop.status.code == 'rejected_odometry'


def test_no_setpoint_before_the_law_has_flown_the_vehicle():
    # odometry flows, the reference never comes: ERROR, but nothing is published (the
    # failsafe takes over a vehicle the law flew; it never claims one it did not)
    bench = Bench()
    bench.send_odometry(0)
    assert bench.wait(1.0, resend=0) == []
    assert (bench.loop.status.level, bench.loop.status.code) == (ERROR, 'no_reference')
    assert 'nothing published' in bench.loop.status.message
    [command] = bench.send_reference(0)      # the reference comes: the law answers sample 0
    assert command.kind == 'law' and command.stamp == 0


def lockstep(bench, k: int, seconds: float, reference: bool) -> int:
    """
    Fly a lockstep plant for ``seconds`` of steady time from sample k; return the next k.

    As ``lgvi_plant`` does: odom_k, then wait for the command stamped t_k (watchdog looks
    10 ms apart, odom_k re-sent every 0.25 s), step with it, k + 1. The trajectory publisher
    sends its window at each sample while ``reference``.
    """
    end = bench.steady + round(seconds * 1e9)
    while bench.steady < end:
        if reference:
            bench.send_reference(k)
        answers = bench.send_odometry(k)
        looks = 0
        while not any(c.stamp == k * bench.dt_ns for c in answers) and bench.steady < end:
            looks += 1
            answers = bench.watch() + (bench.send_odometry(k) if looks % 25 == 0 else [])
        if not answers:
            break
        bench.step([c for c in answers if c.stamp == k * bench.dt_ns][-1])
        bench.steady += MS
        k += 1
    return k


def test_one_stamp_one_force_when_the_reference_freezes_in_lockstep():
    # issue 16 defect 1: the trajectory publisher frozen for 1.5 s, twice. Every output is
    # stamped at a sample no other output carries; the failsafe answers the samples that
    # waited (at Δt of steady time each), the law the rest.
    bench = Bench()
    k = lockstep(bench, 0, 0.2, reference=True)
    for _ in range(2):
        k = lockstep(bench, k, 1.5, reference=False)
        assert bench.loop.status.code == 'no_reference'
        failsafe = [c for c in bench.out if c.kind == 'failsafe']
        assert failsafe and all(
            np.array_equal(c.force, bench.law.model.hover_force) for c in failsafe)
        k = lockstep(bench, k, 1.0, reference=True)
        assert bench.loop.status.level == OK
    stamps = [c.stamp for c in bench.out if c.kind != 'repeat']
    assert len(stamps) == len(set(stamps)) == k
    assert stamps == sorted(stamps)
    kinds = [c.kind for c in bench.out if c.kind != 'repeat']
    assert kinds.count('failsafe') > 100 and kinds.count('law') > 100


def test_the_failsafe_for_stale_odometry_is_stamped_after_every_stamp_sent():
    bench = Bench()
    bench.fly(0, 50)
    last = bench.out[-1].stamp
    failsafe = bench.watch(looks=80, every=10 * MS)   # 0.8 s without odometry
    assert failsafe and all(c.kind == 'failsafe' for c in failsafe)
    assert all(c.stamp > last for c in failsafe)
    assert bench.loop.status.code == 'stale_odometry'


@pytest.mark.parametrize('wait', [0.1, 3.0])
def test_a_reset_long_after_the_end_flies_again_from_k_0(wait):
    # issue 16 defect 2: the run ends at 0.5 s, the stale-odometry failsafe takes over; a
    # ~/reset `wait` s later starts the stream at k = 0 again: the law answers it (a new
    # timeline), from the reference windows of the new timeline
    bench = Bench()
    bench.fly(0, 50)
    bench.watch(looks=round(wait / 0.01) + 1)
    bench.state = plant_from(PlantSettings(dt=bench.settings.dt))[1]
    bench.node = 0
    before = len(bench.out)
    assert lockstep(bench, 0, 1.0, reference=True) > 50
    again = [c for c in bench.out[before:] if c.kind != 'repeat']
    assert again[0].stamp == 0 and {c.kind for c in again} == {'law'}
    assert bench.loop.status.level == OK


def test_a_reset_with_the_reference_first_keeps_its_points():
    bench = Bench()
    bench.fly(0, 50)
    bench.watch(looks=300)
    bench.node = 0
    bench.send_reference(0)                  # the publisher's new timeline arrives first
    [command] = bench.send_odometry(0, plant_from(PlantSettings())[1])
    assert command.kind == 'law' and command.stamp == 0


def test_a_jump_back_in_one_stream_is_a_resynchronisation_on_the_second_sample():
    bench = Bench(max_tilt=0.0)   # the 1.2 m jump asks for more than the default 45° of tilt
    bench.fly(0, 50)
    bench.send_reference(0)
    assert bench.send_odometry(0) == []       # one sample far behind: refused
    assert bench.loop.status.code == 'rejected_odometry'
    [command] = bench.send_odometry(1)        # the next continues it: the stream moved
    assert command.kind == 'law'
    assert bench.loop.status.level == OK


def test_the_failsafe_zero_hands_over_no_force():
    bench = Bench(failsafe='zero')
    bench.fly(0, 10)
    [failsafe, *_] = bench.watch(looks=60)
    np.testing.assert_array_equal(failsafe.force, np.zeros(3))


def test_a_tracking_error_beyond_the_limit_is_an_error_with_its_code():
    bench = Bench(max_position_error=0.1)
    bench.send_reference(0)
    far = State(np.array([5.0, 0.0, 0.0]), np.zeros(3))
    bench.send_odometry(0, far)
    assert (bench.loop.status.level, bench.loop.status.code) == (ERROR, 'tracking_error')


def codes(statuses):
    return [status.code for status in statuses]


def test_diagnostics_at_once_above_the_last_level_else_rate_limited():
    loop = Bench().loop
    assert codes(loop.diagnostics(0)) == ['waiting']
    loop.now = 50 * MS
    loop.report(OK, 'tracking', 'tracking')
    assert loop.diagnostics(50 * MS) == []                  # a change, within 0.1 s
    assert codes(loop.diagnostics(100 * MS)) == ['tracking']
    loop.now = 101 * MS
    loop.report(WARN, 'gap', 'a gap')
    loop.report(OK, 'tracking', 'tracking')                 # replaced at once
    assert codes(loop.diagnostics(101 * MS)) == ['gap']     # above: it went out all the same
    loop.now = 250 * MS
    loop.report(WARN, 'time_jump', 'time jumped')            # the same level, 0.15 s later
    assert codes(loop.diagnostics(250 * MS)) == ['time_jump']
    assert loop.diagnostics(900 * MS) == []                 # unchanged: once a second
    assert codes(loop.diagnostics(1250 * MS)) == ['time_jump']


class TimerBench(Bench):
    def __init__(self, **changes):
        super().__init__(sampling='timer', **changes)

    def tick(self, node_ns: int) -> list:
        self.node = node_ns
        self.steady += self.dt_ns
        return self.keep(self.loop.tick(node_ns, self.steady))

    def odometry_at(self, stamp: int, state: State) -> list:
        return self.keep(self.loop.odometry(stamp, 'odom', state, self.node, self.steady))

    def fly(self, k0: int, k1: int) -> None:
        """Ticks k0 ... k1-1, each with its reference window and odometry stamped at it."""
        for k in range(k0, k1):
            self.send_reference(k)
            self.odometry_at(k * self.dt_ns, self.state)
            self.tick(k * self.dt_ns)


def test_timer_sampling_predicts_the_odometry_to_the_tick():
    bench = TimerBench()
    bench.send_reference(0)
    bench.odometry_at(0, bench.state)
    [first] = bench.tick(0)
    bench.send_reference(1)
    late = 3 * MS                                   # odometry 7 ms before the tick
    b, v = bench.law.model.predict(bench.state.position, bench.state.velocity, first.force,
                                   0.003)
    bench.node = late
    bench.odometry_at(late, State(b, v))
    [second] = bench.tick(bench.dt_ns)
    p, w = bench.law.model.predict(b, v, first.force, 0.007)
    expected = bench.law.force(p, w, bench.helix.preview(1, bench.settings.dt, 3))
    np.testing.assert_allclose(second.force, expected.force, rtol=1e-12)
    assert bench.loop.status.level == OK


def test_timer_sampling_refused_odometry_is_an_error_on_the_answer_by_its_code():
    bench = TimerBench()
    bench.send_reference(0)
    bench.odometry_at(0, bench.state)
    bench.tick(0)
    bench.node = 10 * MS
    bench.odometry_at(10 * MS - 2 * 10 ** 9, bench.state)   # 2 s behind the node clock
    bench.send_reference(1)
    [answer] = bench.tick(10 * MS)
    assert answer.kind == 'law'
    assert bench.loop.status.code == 'answering_old_odometry'


def test_timer_sampling_failsafe_answers_the_waiting_tick_once():
    bench = TimerBench()
    bench.keep(bench.loop.reference('odom', bench.window(0, 3), 0, 0))
    bench.odometry_at(0, bench.state)
    bench.tick(0)
    bench.odometry_at(5 * MS, bench.state)
    assert bench.tick(10 * MS) == []           # no reference for t_1 yet
    [failsafe] = bench.watch(looks=60)[:1]
    assert failsafe.kind == 'failsafe' and failsafe.stamp == 10 * MS
    assert bench.send_reference(1) == []       # t_1 was answered by the failsafe


def test_timer_sampling_failsafe_in_a_paused_simulation_is_stamped_where_it_stands():
    # a simulator that stops its /clock and its odometry (paused, or starved): the failsafe
    # takes over on the steady clock, stamped at the simulated time, never ahead of it, and
    # never at an answered tick (CI, stop 21: stamps ran 0.5 s ahead of a stopped /clock)
    bench = TimerBench()
    bench.fly(0, 10)
    answered = {c.stamp for c in bench.out}
    failsafe = bench.watch(looks=200)                # 2 s of steady time, the clock stopped
    assert failsafe and all(c.kind == 'failsafe' for c in failsafe)
    stamps = [c.stamp for c in failsafe]
    assert stamps == sorted(set(stamps)) and not answered & set(stamps)
    assert all(9 * bench.dt_ns < s < 9 * bench.dt_ns + MS for s in stamps)
    assert all(s % bench.dt_ns for s in stamps)      # off the Δt grid


@pytest.mark.parametrize('noise', [1e-15, 1e-12, 1e-10])
def test_a_source_sitting_on_the_setpoint_reads_ok(noise):
    # issue 19: odometry of a vehicle on its hover point, off by rounding-level noise; 𝒱 rises
    # by what that noise carries through the β-term (not Lipschitz at b̃ = 0), 1e-20 ... 1e-16,
    # which the old floor (1e-9 relative, 1e-20 absolute) called a WARN in 27 % of the samples
    settings = ControllerSettings()
    loop = ControllerLoop(settings, law_from(settings))
    dt, hover, rng = loop.dt_ns, Hover((0.0, 0.0, 1.0)), np.random.default_rng(1)
    loop.reference('odom', {k * dt: hover.sample(k * settings.dt) for k in range(600)}, 0, 0)
    codes = []
    for k in range(500):
        state = State(np.array([0.0, 0.0, 1.0]) + noise * rng.standard_normal(3),
                      noise * rng.standard_normal(3))
        loop.odometry(k * dt, 'odom', state, k * dt, k * dt)
        codes.append(loop.status.code)
    assert codes == ['tracking'] * 500


def test_a_rise_beyond_what_the_model_error_explains_is_a_warn():
    # the floor keeps the certificate strict on the model: on the LGVI plant (model error at
    # rounding) a reference moved by 1 mm from what the last preview said (a re-planned path)
    # makes 𝒱 rise far above the floor of the model error: WARN, with the rise as a value; a
    # vehicle nudged by 5e-10 m, within the floor, is no news
    bench = Bench(beta=0.01, kappa=0.009, beta_rate=0.0, kappa_rate=0.0)
    bench.fly(0, 200)
    bench.state = State(bench.state.position, bench.state.velocity + 5e-8)   # Δt x 5e-8 m/s
    bench.send_reference(200)
    bench.step(bench.send_odometry(200)[0])
    assert bench.loop.status.code == 'tracking'
    moved = {t: ReferencePoint(point.position + 1e-3, point.velocity, point.acceleration)
             for t, point in bench.window(201).items()}
    bench.keep(bench.loop.reference('odom', moved, bench.node, bench.steady))
    bench.send_odometry(201)
    status = bench.loop.status
    assert (status.level, status.code) == (WARN, 'lyapunov_rise')
    assert status.values['model_error'] < 1e-9
    assert status.values['V'] > bench.law.lyapunov_floor(1e-9)


def test_the_end_of_a_run_is_an_idle_state_not_an_error():
    # issue 19: the bundled plants leave odom at t_final; the loop, told there is no publisher,
    # reads WARN idle (logged once), where a source that stays but stops is ERROR stale
    # odometry; the failsafe output goes on as set in both
    ended, stopped = Bench(), Bench()
    for bench, sources in ((ended, 0), (stopped, 1)):
        bench.fly(0, 100)
        bench.loop.log.clear()
        for _ in range(300):                       # 3 s of watchdog looks
            bench.steady += 10 * MS
            bench.keep(bench.loop.watch(bench.node, bench.steady, sources))
    assert (ended.loop.status.level, ended.loop.status.code) == (WARN, 'idle')
    assert ended.loop.status.message.startswith('idle since t = 0.990000 s: the odometry '
                                                'source left')
    assert [level for level, _ in ended.loop.log] == [WARN]
    assert (stopped.loop.status.level, stopped.loop.status.code) == (ERROR, 'stale_odometry')
    assert all(c.kind == 'failsafe' for c in ended.out[100:]) and len(ended.out) > 150


def test_a_source_that_left_may_come_back_numbered_from_1():
    # a plant reset at once after its end makes its odom publisher again, whose messages DDS
    # numbers from 1: a new source, not a second one (which a source that stays is)
    for sources, refused in ((0, False), (1, True)):
        bench = Bench()
        assert bench.loop.foreign('odometry', 500) is None
        bench.fly(0, 10)
        bench.steady += 10 * MS
        bench.loop.watch(bench.node, bench.steady, sources)   # fresh odometry: no fault
        assert (bench.loop.foreign('odometry', 1) is not None) == refused


def test_the_silent_failsafe_publishes_nothing_and_says_why():
    # issue 19: a hold keeps an autopilot's offboard mode alive and so disables its own
    # offboard-loss failsafe; silent hands the vehicle back to it
    bench = Bench(failsafe='silent')
    bench.fly(0, 10)
    count = len(bench.out)
    bench.watch(looks=100)
    assert len(bench.out) == count
    status = bench.loop.status
    assert (status.level, status.code) == (ERROR, 'stale_odometry')
    assert "silent: no setpoint, the autopilot's own failsafe acts" in status.message


def test_a_long_fault_is_one_message_with_its_numbers_in_the_values():
    # issue 19: the end of a run is not a new ERROR line every look (the age is a value)
    bench = Bench()
    bench.fly(0, 10)
    bench.watch(looks=300)
    assert [message for level, message in bench.loop.log if level == ERROR] == [
        bench.loop.status.message]
    assert bench.loop.status.values['odometry_age_s'] > 2.5


@pytest.mark.parametrize('offset', [0.3, -0.3])
def test_a_source_clock_off_by_0_3_s_is_refused_or_shown(offset):
    # issue 17: a companion computer without time synchronisation. Ahead: refused, naming the
    # offset and the fix (never rolled back in time with status OK). Behind: as large a
    # latency, rolled forward (no stream can tell the two apart without a time sync), and
    # the age is on /diagnostics.
    bench = TimerBench()
    bench.helix = Hover(tuple(bench.state.position))      # at rest on its setpoint: no clip
    bench.send_reference(0)
    shift = round(offset * 1e9)
    for k in range(20):
        bench.steady += MS
        bench.node = k * bench.dt_ns + 400 * MS
        bench.send_reference(k + 40)
        bench.odometry_at(bench.node + shift, bench.state)
        bench.tick(bench.node)
    status = bench.loop.status
    if offset > 0:
        assert (status.level, status.code) == (ERROR, 'rejected_odometry')
        assert 'ahead of the node clock on arrival' in status.message
        assert status.values['offset_s'] == pytest.approx(0.3)
        assert 'synchronise' in status.message
        assert not [c for c in bench.out if c.kind == 'law']
    else:   # flown, rolled forward, but never OK: latency or a clock behind, it cannot tell
        assert status.values['odometry_age_s'] == pytest.approx(0.3)
        assert (status.level, status.code) == (WARN, 'odometry_late')
        assert 'synchronise' in status.message


def test_timer_sampling_a_stream_that_stops_says_one_thing_then_idle_when_it_left():
    # beside a mocap-like rclpy source (30 Hz, wall stamps) that stopped: the old loop said
    # prediction_limit with the age in its text, a new message (and a log line) every look, and
    # never idle; now stale odometry is one stable ERROR, and idle once the source has left
    bench = TimerBench()
    bench.fly(0, 20)
    bench.send_reference(20)
    bench.loop.log.clear()
    messages = set()
    for k in range(20, 120):                           # 1 s of ticks, no odometry
        bench.tick(k * bench.dt_ns)
        bench.keep(bench.loop.watch(bench.node, bench.steady, 1))
        if bench.loop.status.level == ERROR:
            messages.add(bench.loop.status.message)
    assert bench.loop.status.code == 'stale_odometry'
    assert len(messages) <= 2                          # prediction_limit, then stale: stable
    assert len(bench.loop.log) <= 2
    for k in range(120, 140):
        bench.tick(k * bench.dt_ns)
        bench.keep(bench.loop.watch(bench.node, bench.steady, 0))
    assert (bench.loop.status.level, bench.loop.status.code) == (WARN, 'idle')
    assert bench.loop.log[-1][0] == WARN and 'idle since' in bench.loop.log[-1][1]  # said, once
    assert sum('idle since' in message for _, message in bench.loop.log) == 1


def test_a_condition_keeps_one_message_while_it_lasts_its_numbers_are_values():
    # issue 19: times, ages and counters inside the text made a new message at every look, so
    # diagnostic_aggregator could not group a status and the log said it again every second
    bench = Bench()
    bench.keep(bench.loop.reference('odom', bench.window(0, 12), 0, 0))
    bench.fly(0, 10, reference=False)
    messages, waited = set(), []
    for look in range(1, 150):                         # the reference stops, odometry flows
        if look % 25 == 0:
            bench.send_odometry(10)
        bench.watch()
        if bench.loop.status.code == 'no_reference':
            messages.add(bench.loop.status.message)
            waited.append(bench.loop.status.values.get('waiting_t'))
    assert len(messages) == 1 and waited[0] == pytest.approx(10 * bench.settings.dt)
    timer = TimerBench()
    timer.fly(0, 5)
    refused = set()
    for k in range(5, 15):                             # a source 2 s behind, then 3 s
        timer.send_reference(k)
        timer.odometry_at(k * timer.dt_ns - (2 + k % 2) * 10 ** 9, timer.state)
        refused.add(timer.loop.status.message)
        offset = timer.loop.status.values['offset_s']
        timer.tick(k * timer.dt_ns)
    assert len(refused) == 1 and offset == pytest.approx(-2.0 - 14 % 2, abs=0.02)
    monitor = CertificateMonitor()                     # two gaps, the same words
    verdicts = [monitor.judge(k, 1.0, False, k * 0.01) for k in (0, 5, 9)]
    assert verdicts[1].message == verdicts[2].message and verdicts[2].code == 'gap'


@pytest.mark.parametrize('clock', ['lockstep', 'wall'])
def test_an_answer_is_late_when_the_stream_moved_on_not_when_a_simulation_waited(clock):
    # a loaded machine makes every lockstep answer take 5 Δt of wall time: the simulated
    # clock waits for it (the plant steps on the answer), so nothing is late; on the wall
    # clock the same answer is 5 Δt behind the stream: WARN late (it was WARN both ways, and
    # a loaded lockstep run read late: test_ros_pipeline.py's dropout parity run)
    bench = Bench(dt=0.01)
    bench.send_reference(0)
    for k in range(40):
        if k % 25 == 20:
            bench.send_reference(k + 1)
        (command,) = bench.send_odometry(k)
        wall = k * bench.dt_ns                      # reception on the system clock
        command = dataclasses.replace(command, arrived=wall)
        published = wall + 5 * bench.dt_ns
        node = bench.node if clock == 'lockstep' else k * bench.dt_ns + 5 * bench.dt_ns
        bench.loop.took(command, wall, published, node)
        bench.step(command)
    assert (bench.loop.status.code == 'late') == (clock == 'wall')
    assert sum(bench.loop.late) == (0 if clock == 'lockstep' else 40)
