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

"""The logic the controller node reports, tested without processes: preview, certificate, time."""

from dftc_ros.core.errors import PreviewError
from dftc_ros.core.monitor import CertificateMonitor, ERROR, OK, Quantiles, WARN
from dftc_ros.core.simulate import metrics_of
from dftc_ros.core.timing import dt_nanoseconds, sample_index, sample_stamp, Timeline
from dftc_ros.core.trajectory import Helix, hermite, ReferencePoint, ReferenceTrack
import numpy as np
import pytest


def test_levels_are_the_diagnostic_status_bytes():
    assert (OK, WARN, ERROR) == (0, 1, 2)


def test_a_falling_lyapunov_value_is_ok_and_a_rise_is_a_warning_with_its_size():
    monitor = CertificateMonitor()
    assert monitor.judge(0, 1.0, False, 0.0).level == OK
    verdict = monitor.judge(1, 0.5, False, 0.01)
    assert (verdict.level, verdict.message, verdict.rise) == (OK, 'tracking', -0.5)
    monitor.judge(2, 0.25, False, 0.02)
    verdict = monitor.judge(3, 0.5, False, 0.03)
    assert verdict.level == WARN and verdict.rise == 0.25
    assert verdict.message == 'Lyapunov value increased beyond float noise (by the value V_rise)'


def test_float_noise_is_not_a_rise():
    monitor = CertificateMonitor()
    monitor.judge(0, 1e-27, False, 0.0)
    assert monitor.judge(1, 5e-27, False, 0.01).level == OK       # below 1e-20 absolute
    monitor.judge(2, 1.0, False, 0.02)
    assert monitor.judge(3, 1.0 + 1e-10, False, 0.03).level == OK  # below 1e-9 relative


def test_a_gap_restarts_the_comparison_and_is_reported_once():
    monitor = CertificateMonitor()
    monitor.judge(0, 0.1, False, 0.0)
    verdict = monitor.judge(5, 0.9, False, 0.05)
    assert verdict.level == WARN and verdict.message.startswith('sample gap: ')
    assert verdict.rise == 0.0 and monitor.gaps == 1
    assert monitor.judge(6, 0.8, False, 0.06).level == OK


def test_a_gap_that_ends_a_failsafe_is_a_recovery():
    monitor = CertificateMonitor()
    monitor.judge(0, 0.1, False, 0.0)
    monitor.restart()
    verdict = monitor.judge(50, 0.9, False, 0.5, recovering=True)
    assert (verdict.level, verdict.message) == (OK, 'recovered: tracking')


def test_a_clipped_force_is_a_warning():
    verdict = CertificateMonitor().judge(0, 1.0, True, 0.0)
    assert verdict.level == WARN and 'max_thrust or max_tilt' in verdict.message


def test_quantiles_of_the_last_window():
    window = Quantiles(100)
    assert window.report('latency') == {}
    for ns in range(1000, 201_000, 1000):              # 200 samples; the last 100 are kept
        window.add(ns)
    assert window.report('latency') == {'latency_p50_us': 151.0, 'latency_p99_us': 199.0}


def track_of(trajectory, step_ns, n, start_ns=0):
    track = ReferenceTrack()
    track.add({start_ns + i * step_ns: trajectory.sample((start_ns + i * step_ns) * 1e-9)
               for i in range(n)})
    return track


def test_the_track_returns_the_points_on_their_times_bit_for_bit():
    helix = Helix()
    track = ReferenceTrack()       # as the trajectory publisher sends them: t_k = k·Δt
    track.add({k * 10_000_000: point for k, point in enumerate(helix.preview(0, 0.01, 20))})
    preview = track.window(30_000_000, 10_000_000, 3)
    for point, exact in zip(preview, helix.preview(3, 0.01, 3)):
        np.testing.assert_array_equal(point.position, exact.position)


@pytest.mark.parametrize('step, tolerance', [(0.01, 1e-13), (0.05, 1e-9), (0.1, 2e-8)])
def test_between_points_the_quintic_segment_follows_the_helix(step, tolerance):
    helix, step_ns = Helix(), int(round(step * 1e9))
    track = track_of(helix, step_ns, 60)
    rng = np.random.default_rng(1)
    for t in rng.integers(0, 59 * step_ns, 300):
        got, exact = track.sample(int(t)), helix.sample(int(t) * 1e-9)
        assert np.abs(got.position - exact.position).max() < tolerance
        assert np.abs(got.velocity - exact.velocity).max() < 1000 * tolerance


def test_the_quintic_segment_is_exact_for_a_fifth_degree_polynomial():
    c = np.array([0.3, -1.0, 0.5, 2.0, -0.7, 0.2])           # x(t) = Σ c_i t^i

    def point(t):
        powers = np.array([t ** i for i in range(6)])
        d1 = np.array([i * t ** (i - 1) if i else 0.0 for i in range(6)])
        d2 = np.array([i * (i - 1) * t ** (i - 2) if i > 1 else 0.0 for i in range(6)])
        return ReferencePoint(np.full(3, c @ powers), np.full(3, c @ d1), np.full(3, c @ d2))
    for t in (0.1, 0.37, 0.9):
        got = hermite(t, 0.0, 1.0, point(0.0), point(1.0))
        np.testing.assert_allclose(got.position, point(t).position, atol=1e-14)
        np.testing.assert_allclose(got.velocity, point(t).velocity, atol=1e-13)
        np.testing.assert_allclose(got.acceleration, point(t).acceleration, atol=1e-12)


def test_the_track_serves_whole_windows_only_and_forgets_what_lies_behind():
    track = track_of(Helix(), 10_000_000, 8)
    assert track.window(50_000_000, 10_000_000, 3) is not None
    assert track.window(60_000_000, 10_000_000, 3) is None   # t = 0.08 s is not held
    track.forget_before(25_000_000)
    assert track.span() == (20_000_000, 70_000_000)        # the point before stays, for t
    assert track.sample(25_000_000) is not None and track.sample(15_000_000) is None


def test_a_new_message_replaces_the_points_of_its_span():
    track = track_of(Helix(), 10_000_000, 10)
    hover = ReferencePoint(np.zeros(3))
    track.add({35_000_000: hover, 55_000_000: hover})
    assert 40_000_000 not in track.points and 30_000_000 in track.points
    np.testing.assert_array_equal(track.sample(45_000_000).position, np.zeros(3))


def test_the_track_holds_at_most_its_capacity():
    track = ReferenceTrack(capacity=5)
    track.add({i: ReferencePoint(np.zeros(3)) for i in range(8)})
    assert track.span() == (0, 4)


def test_a_stamp_becomes_k_in_integer_nanoseconds():
    dt_ns = dt_nanoseconds(0.1)
    assert dt_ns == 100_000_000
    for k in (0, 1, 7, 10**7):
        assert sample_index(sample_stamp(k, dt_ns), dt_ns) == k
    with pytest.raises(PreviewError, match='not on the'):
        sample_index(150_000_000, dt_ns)


def test_metrics_of_a_series_are_those_of_its_definition():
    t = np.arange(6) * 0.1
    lyapunov = np.array([1.0, 0.5, 0.7, 0.2, 0.25, 0.0])    # rises of 0.2 and 0.05
    errors = np.array([[1.0, 0, 0], [0.5, 0, 0], [1e-7, 0, 0], [2e-6, 0, 0], [0, 0, 0],
                       [1e-9, 0, 0]])
    force = np.array([[3.0, 4.0, 0.0]] * 6)
    metrics, settling = metrics_of(t, lyapunov, errors, force)
    assert metrics.dv_max == pytest.approx(0.2)
    assert settling == pytest.approx(0.4)                # after the 2e-6 m at t = 0.3 s
    assert metrics.final_position_error == 1e-9 and metrics.max_thrust == 5.0
    assert metrics.samples == 6
    never, settling = metrics_of(t, lyapunov, errors[::-1], force)
    assert np.isnan(settling)                            # still 1 m off at the end


def test_a_timeline_continues_repeats_and_gaps():
    timeline = Timeline(max_gap=100)
    assert [timeline.accept(k) for k in (0, 1, 1, 5)] == ['next', 'next', 'repeat', 'gap']


def test_one_far_future_stamp_is_refused_without_poisoning_the_stream():
    timeline = Timeline(max_gap=100)
    timeline.accept(10)
    assert timeline.accept(10**8) == 'refused'
    assert timeline.accept(11) == 'next'              # the stream goes on as if nothing
    assert timeline.last == 11


def test_a_reset_to_zero_restarts_the_timeline_after_one_sample():
    timeline = Timeline(max_gap=100)
    for k in range(500, 510):
        timeline.accept(k)
    assert timeline.accept(0) == 'refused'            # back in time: held
    assert timeline.accept(0) == 'resynchronised'     # the lockstep plant re-sends it
    assert timeline.accept(1) == 'next'


def test_the_sample_clock_counts_ticks_on_its_own_grid():
    from dftc_ros.core.timing import SampleClock
    clock = SampleClock(10_000_000, max_jump=100)
    assert clock.tick(1_000_000_000) == (0, 1_000_000_000)
    assert clock.tick(1_010_400_000) == (1, 1_010_000_000)    # a late tick: its grid time
    assert clock.tick(1_012_000_000) is None                  # fired twice for k = 1
    assert clock.tick(1_040_000_000) == (4, 1_040_000_000)    # missed ticks: a gap
    assert clock.tick(5_000_000) == (0, 5_000_000) and clock.restarted   # a reset
    assert clock.tick(35_000_000) == (3, 35_000_000) and not clock.restarted
    # back by two samples only (a plant's ~/reset shortly after its start): a reset too
    assert clock.tick(15_000_000) == (0, 15_000_000) and clock.restarted


def test_the_model_predicts_with_the_force_in_effect():
    from dftc_ros.core.model import VehicleModel
    model = VehicleModel(2.0, 0.01, (0.0, 0.0, -10.0))
    b, v = model.predict((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 0.0, 10.0), 0.5)
    np.testing.assert_allclose(b, (0.5, 0.0, 1.0 - 0.5 * 5.0 * 0.25))     # a = -5 m/s² in z
    np.testing.assert_allclose(v, (1.0, 0.0, -2.5))
    b0, v0 = model.predict((1.0, 2.0, 3.0), (0.1, 0.2, 0.3), (0.0, 0.0, 0.0), 0.0)
    assert b0.tolist() == [1.0, 2.0, 3.0] and v0.tolist() == [0.1, 0.2, 0.3]


def test_nothing_is_held_between_two_messages():
    # a window stamped on another clock (far ahead) must not make the gap look held
    helix = Helix()
    track = ReferenceTrack()
    track.add({k * 10_000_000: p for k, p in enumerate(helix.preview(0, 0.01, 5))})
    track.add({10**18 + k * 10_000_000: p for k, p in enumerate(helix.preview(0, 0.01, 5))})
    assert track.sample(35_000_000) is not None          # inside the first message
    assert track.sample(45_000_000) is None              # past its last point
    assert track.window(30_000_000, 10_000_000, 3) is None
