"""The logic the controller node reports, tested without processes: preview, certificate, time."""

import numpy as np
import pytest

from dftc_ros.core.errors import PreviewError
from dftc_ros.core.monitor import ERROR, OK, WARN, CertificateMonitor, Quantiles
from dftc_ros.core.simulate import metrics_of
from dftc_ros.core.timing import Timeline, dt_nanoseconds, sample_index, sample_stamp
from dftc_ros.core.trajectory import Helix, PreviewBuffer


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
    assert verdict.message == 'Lyapunov value increased by 2.500e-01 at t = 0.030000 s'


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
    assert verdict.level == WARN and 'sample gap before t = 0.050000 s' in verdict.message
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


def test_the_preview_buffer_serves_whole_windows_only():
    buffer = PreviewBuffer(capacity=5)
    points = dict(enumerate(Helix().preview(0, 0.01, 8)))
    buffer.add(points)
    assert buffer.last() == 4                            # the farthest ahead were dropped
    assert len(buffer.window(2, 3)) == 3
    assert buffer.window(3, 3) is None                   # k = 5 is missing
    buffer.forget_before(2)
    assert buffer.window(0, 1) is None and buffer.window(2, 1) is not None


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
