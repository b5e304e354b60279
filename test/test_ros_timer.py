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
Timer sampling: fts_controller on odometry that is not on its grid (issue 11).

A mocap-like source runs as a separate process (bench/external_odometry.py: a vehicle with a
force lag and drag, 100 Hz odometry with wall-clock stamps and jitter); a simulated clock
that jumps back (a simulator reset) is driven by the test.
"""

import json
import os
from pathlib import Path
import subprocess
import sys
import threading
import time

from conftest import wait_until
from dftc_ros.core.model import State
from dftc_ros.core.trajectory import Hover
from dftc_ros.ros import conversions as cv
from dftc_ros.ros import qos
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]


def test_a_mocap_like_source_is_flown_with_the_defaults(tmp_path, fault_matrix):
    env = dict(os.environ, DFTC_EXTERNAL_LOG=str(tmp_path / 'fts_controller.log'))
    done = subprocess.run([sys.executable, str(ROOT / 'bench' / 'external_odometry.py'),
                           '--seconds', '6', '--domain', os.environ['ROS_DOMAIN_ID']],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result['finite'] and result['accel_setpoints'] > 0
    assert result['force_share'] > 0.5          # the ticks answered (the bench measures ≥ 95 %)
    assert result['hover_error_m'] < 0.02       # from 0.5 m away, lag and drag unmodelled
    assert 'Traceback' not in (tmp_path / 'fts_controller.log').read_text()
    fault_matrix.add('stream', '100 Hz wall-clock odometry, 2 ms jitter, a lagged draggy '
                     'vehicle (timer sampling)', None,
                     f'forces on {result["force_share"]:.0%} of the ticks, all finite; hover '
                     f'error {result["hover_error_m"] * 1e3:.2f} mm after 6 s')


def simulated_clock_controller(launch, probe, ns: str):
    """
    Start fts_controller on timer sampling under a /clock the test publishes, in ``ns``.

    Returns the test's publishers of /clock, odom and reference, and the lists that fill
    with the controller's forces, certificates and /diagnostics, once all are matched.
    """
    launch('fts_controller', '-r', f'__ns:={ns}', '-r', f'/clock:={ns}/clock',
           '-p', 'sampling:=timer', '-p', 'use_sim_time:=true')
    node = probe.node
    clock_pub = node.create_publisher(Clock, f'{ns}/clock', qos.CLOCK)
    odom_pub = node.create_publisher(Odometry, f'{ns}/odom', qos.CONTROL)
    ref_pub = node.create_publisher(MultiDOFJointTrajectory, f'{ns}/reference', qos.CONTROL)
    force_sub, forces = probe.collect(WrenchStamped, f'{ns}/force_setpoint')
    cert_sub, certificates = probe.collect(Float64MultiArray, f'{ns}/certificate')
    diag_sub, diags = probe.collect(DiagnosticArray, '/diagnostics')
    wait_until(lambda: odom_pub.get_subscription_count() and clock_pub.get_subscription_count()
               and ref_pub.get_subscription_count(), 20, 'the controller to match')
    probe.matched(force_sub, cert_sub, diag_sub)
    return clock_pub, odom_pub, ref_pub, forces, certificates, diags


def test_timer_sampling_follows_a_simulated_clock_through_a_reset(launch, probe, fault_matrix):
    ns = '/timer'
    clock_pub, odom_pub, ref_pub, forces, _, diags = simulated_clock_controller(launch, probe, ns)
    hover = Hover((0.0, 0.0, 1.0))
    state = State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))

    def run(start_ns, steps):
        ref_pub.publish(cv.preview_to_trajectory(hover.preview(0, 0.01, steps + 100),
                                                 start_ns, 10_000_000, 'odom'))
        for i in range(steps):                 # the simulator: 5 ms steps, odometry at 20 Hz
            t = start_ns + i * 5_000_000
            clock_pub.publish(cv.clock(t))
            if i % 10 == 0:
                odom_pub.publish(cv.state_to_odometry(state, t, 'odom', 'base_link'))
            time.sleep(0.002)

    def stamps():
        return [cv.from_time(f.header.stamp) for f in list(forces)]
    run(100 * 10**9, 300)
    wait_until(lambda: len(stamps()) > 50, 10, 'forces on the simulated clock')
    assert all(100 * 10**9 <= s < 102 * 10**9 for s in stamps())   # its own t_k, sim time
    count, sent = len(forces), time.monotonic()
    run(0, 300)                                # the simulator restarts at t = 0
    status = wait_until(lambda: [s for a in list(diags) for s in a.status
                                 if ns in s.name and 'node clock jumped' in s.message], 10,
                        'the reset reported')[0]
    detected = time.monotonic() - sent
    assert status.level == DiagnosticStatus.WARN
    wait_until(lambda: [s for s in stamps()[count:] if s < 2 * 10**9], 10,
               'forces after the reset')
    fault_matrix.add('timing', 'timer sampling: the simulated clock jumps back to 0',
                     detected, 'WARN "the node clock jumped ... the recursion restarts here"; '
                     'forces on the new timeline from the next tick')


def test_timer_sampling_refuses_odometry_from_another_clock(launch, probe):
    # a source stamping from t = 0 (a simulator's clock) next to a controller on wall time
    ns = '/otherclock'
    launch('fts_controller', '-r', f'__ns:={ns}', '-p', 'sampling:=timer')
    odom_pub = probe.node.create_publisher(Odometry, f'{ns}/odom', qos.CONTROL)
    force_sub, forces = probe.collect(WrenchStamped, f'{ns}/force_setpoint')
    diag_sub, diags = probe.collect(DiagnosticArray, '/diagnostics')
    wait_until(lambda: odom_pub.get_subscription_count(), 20, 'the controller to match')
    probe.matched(diag_sub)
    state = State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    for k in range(20):
        odom_pub.publish(cv.state_to_odometry(state, k * 10_000_000, 'odom', 'base_link'))
        time.sleep(0.01)
    status = wait_until(lambda: [s for a in list(diags) for s in a.status
                                 if ns in s.name and 'behind the node clock' in s.message], 10,
                        'the refusal')[0]
    assert status.level == DiagnosticStatus.ERROR and 'use_sim_time' in status.message
    assert not forces                          # nothing predicted across 1.8e9 s


def test_our_trajectory_publisher_on_wall_time_feeds_a_timer_controller(launch, probe):
    # a vehicle held at the hover point, on the wall clock: the force is about the hover force
    from std_srvs.srv import Trigger
    ns = '/walltime'
    launch('trajectory_publisher', '-r', f'__ns:={ns}', '-p', 'type:=hover',
           '-p', 'centre:=[0.0, 0.0, 1.0]')
    launch('fts_controller', '-r', f'__ns:={ns}', '-p', 'sampling:=timer')
    node = probe.node
    odom_pub = node.create_publisher(Odometry, f'{ns}/odom', qos.CONTROL)
    ref_sub, refs = probe.collect(MultiDOFJointTrajectory, f'{ns}/reference')
    force_sub, forces = probe.collect(WrenchStamped, f'{ns}/force_setpoint')
    cert_sub, certificates = probe.collect(Float64MultiArray, f'{ns}/certificate')
    wait_until(lambda: odom_pub.get_subscription_count(), 20, 'the controller to match')
    probe.matched(ref_sub, force_sub, cert_sub)
    wait_until(lambda: refs, 10, 'a reference window')
    start = cv.from_time(refs[-1].header.stamp)
    assert abs(start - time.time_ns()) < 5 * 10**9      # stamped on the node (wall) clock
    state = State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    for _ in range(60):                                  # 30 Hz odometry, wall stamps
        last_odometry = time.time_ns()
        odom_pub.publish(cv.state_to_odometry(state, last_odometry, 'odom', 'base_link'))
        time.sleep(1 / 30)
    wait_until(lambda: len([f for f in list(forces)
                            if cv.from_time(f.header.stamp) <= last_odometry]) > 20, 10,
               'forces from the wall-time reference')
    # the ticks while odometry came (after it stops, the failsafe takes over in max_prediction:
    # CI, stop 21, looked at the last forces after a starved test thread woke up too late)
    flown = [f for f in list(forces) if cv.from_time(f.header.stamp) <= last_odometry][-10:]
    # about -m g in ENU: the held "vehicle" ignores the force that the prediction to each tick
    # assumes, so the force wanders about the hover force, but the reference is the one used
    for force in flown:
        assert cv.wrench_to_force(force).tolist() == pytest.approx((0.0, 0.0, 39.24), abs=8.0)
    # ... and each is the law's answer, not a failsafe's hover (issue 16, defect 9): its
    # certificate came with it, at its stamp
    answered = {round(c.data[0] * 1e9) for c in list(certificates)}
    assert all(abs(min(answered, key=lambda t: abs(t - cv.from_time(f.header.stamp)))
                   - cv.from_time(f.header.stamp)) < 1000 for f in flown)
    client = node.create_client(Trigger, f'{ns}/trajectory_publisher/start')
    assert client.wait_for_service(10.0)
    count = len(refs)
    future = client.call_async(Trigger.Request())
    wait_until(future.done, 10, 'the ~/start answer')
    assert future.result().success and 'trajectory started at' in future.result().message
    wait_until(lambda: len(refs) > count, 10, 'a window after ~/start')
    assert cv.from_time(refs[-1].header.stamp) > start  # t = 0 moved to now


def test_no_ok_while_newer_odometry_is_refused(launch, probe):
    # timer sampling answers from the last valid odometry for up to odom_timeout; while newer
    # odometry is being refused (here: a source whose clock fell 100 s behind) it must not say OK
    ns = '/refusing'
    launch('fts_controller', '-r', f'__ns:={ns}', '-p', 'sampling:=timer')
    node = probe.node
    odom_pub = node.create_publisher(Odometry, f'{ns}/odom', qos.CONTROL)
    ref_pub = node.create_publisher(MultiDOFJointTrajectory, f'{ns}/reference', qos.CONTROL)
    diag_sub, diags = probe.collect(DiagnosticArray, '/diagnostics')
    force_sub, forces = probe.collect(WrenchStamped, f'{ns}/force_setpoint')
    wait_until(lambda: odom_pub.get_subscription_count() and ref_pub.get_subscription_count(),
               20, 'the controller to match')
    probe.matched(diag_sub, force_sub)
    ref_pub.publish(cv.preview_to_trajectory(Hover((0.0, 0.0, 1.0)).preview(0, 0.01, 3000),
                                             time.time_ns(), 10_000_000, 'odom'))
    state = State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    for _ in range(30):
        odom_pub.publish(cv.state_to_odometry(state, time.time_ns(), 'odom', 'base_link'))
        time.sleep(0.02)
    wait_until(lambda: forces, 10, 'forces from valid odometry')

    def ours():
        return [s for a in list(diags) for s in a.status if ns in s.name]
    seen = len(ours())
    for _ in range(30):                       # the source's clock falls 100 s behind
        odom_pub.publish(cv.state_to_odometry(state, time.time_ns() - 100 * 10**9, 'odom',
                                              'base_link'))
        time.sleep(0.02)
    after = ours()[seen:]
    first = next(i for i, s in enumerate(after) if 'behind the node clock' in s.message)
    assert all(s.level == DiagnosticStatus.ERROR for s in after[first:]), [
        (s.level, s.message[:60]) for s in after[first:]]


def test_timer_sampling_leaves_its_failsafe_once_the_reference_comes(
        launch, probe, fault_matrix):
    # odometry with no reference: the ticks wait for their points, the failsafe holds; a
    # reference that comes then must bring the law's answers back (it stayed in the failsafe
    # for good before 141a8c3: only an answer cleared the wait that kept it there)
    ns = '/lateref'
    launch('fts_controller', '-r', f'__ns:={ns}', '-p', 'sampling:=timer')
    node = probe.node
    odom_pub = node.create_publisher(Odometry, f'{ns}/odom', qos.CONTROL)
    ref_pub = node.create_publisher(MultiDOFJointTrajectory, f'{ns}/reference', qos.CONTROL)
    diag_sub, diags = probe.collect(DiagnosticArray, '/diagnostics')
    force_sub, forces = probe.collect(WrenchStamped, f'{ns}/force_setpoint')
    cert_sub, certificates = probe.collect(Float64MultiArray, f'{ns}/certificate')
    wait_until(lambda: odom_pub.get_subscription_count() and ref_pub.get_subscription_count(),
               20, 'the controller to match')
    probe.matched(diag_sub, force_sub, cert_sub)
    state = State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    stop = threading.Event()

    def source():                              # 100 Hz odometry, wall-clock stamps
        while not stop.wait(0.01):
            odom_pub.publish(cv.state_to_odometry(state, time.time_ns(), 'odom', 'base_link'))

    def ours():
        return [s for a in list(diags) for s in a.status if ns in s.name]
    thread = threading.Thread(target=source, daemon=True)
    thread.start()
    try:
        failsafe = wait_until(lambda: [s for s in ours() if 'no reference' in s.message], 10,
                              'the failsafe for the missing reference')[0]
        # the law never flew this vehicle: the failsafe does not claim it (no setpoint at
        # all, so an autopilot keeps its own mode), and says so
        assert failsafe.level == DiagnosticStatus.ERROR
        assert 'nothing published: the law has not flown the vehicle yet' in failsafe.message
        assert not forces and not certificates
        # a hover point 0.2 m above the held vehicle: the law's force is not the hover force
        reference = cv.preview_to_trajectory(Hover((0.0, 0.0, 1.2)).preview(0, 0.01, 3000),
                                             time.time_ns(), 10_000_000, 'odom')
        seen, count, sent = len(ours()), len(forces), time.monotonic()
        ref_pub.publish(reference)
        wait_until(lambda: certificates, 5, 'a certificate after the reference')
        recovered = time.monotonic() - sent
        wait_until(lambda: len(certificates) > 20, 5, 'certificates flowing again')
        wait_until(lambda: [s for s in ours()[seen:] if 'failsafe' not in s.message], 5,
                   'a status that is not the failsafe')
        time.sleep(0.3)
    finally:
        stop.set()
        thread.join(2.0)
    after = ours()[seen:]
    last = after[-1]
    assert last.level != DiagnosticStatus.ERROR and 'failsafe' not in last.message, [
        (s.level, s.message[:80]) for s in after]
    answers = [cv.wrench_to_force(f) for f in list(forces)[count:]][-10:]
    assert len(answers) == 10
    assert all(f.tolist() != pytest.approx((0.0, 0.0, 4.0 * 9.81), abs=0.1) for f in answers)
    fault_matrix.add('input', 'timer sampling: odometry for 0.5 s and more with no reference '
                     '(the law never flew the vehicle), then the reference', recovered,
                     'ERROR "no reference for t_k ... nothing published": no setpoint before '
                     "the law's first answer; answers of the law from the first tick the "
                     'reference covers')


def test_timer_sampling_forgets_the_reference_behind_its_ticks(launch, probe):
    # a long run: 11 windows of 1000 points, more than the 10 000 a ReferenceTrack holds. The
    # controller must forget the points behind its last answer (it forgot by its own tick
    # count k·Δt, never anything, and once full it dropped every new window: 'no reference')
    ns = '/long'
    clock_pub, odom_pub, ref_pub, forces, certificates, diags = simulated_clock_controller(
        launch, probe, ns)
    hover = Hover((0.0, 0.0, 1.0))
    state = State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))
    step = 500_000_000                         # the simulated clock moves 0.5 s at a time
    start = 1000 * 10**9                       # from t = 1000 s (the ticks' k·Δt is not t_k)
    for i in range(240):                       # for 120 s
        t = start + i * step
        if i % 20 == 0:                        # a window of 1000 points, 10 s, every 10 s
            ref_pub.publish(cv.preview_to_trajectory(hover.preview(0, 0.01, 1001), t,
                                                     10_000_000, 'odom'))
        odom_pub.publish(cv.state_to_odometry(state, t, 'odom', 'base_link'))
        clock_pub.publish(cv.clock(t))
        time.sleep(0.01)
    late = start + 110 * 10**9
    # the law's answers (certificates), not a failsafe's hover force
    wait_until(lambda: [c for c in list(certificates) if c.data[0] * 1e9 >= late - 1e3], 10,
               'answers of the law after 110 s of simulated time')
    time.sleep(1.0)                            # reference_timeout is 0.5 s
    statuses = [s for a in list(diags) for s in a.status if ns in s.name]
    assert not [s for s in statuses if 'no reference' in s.message], \
        [s.message for s in statuses if 'no reference' in s.message][:1]
    hover_force = (0.0, 0.0, 4.0 * 9.81)
    last = [f for f in list(forces) if cv.from_time(f.header.stamp) >= late]
    assert last and all(abs(f.wrench.force.z - hover_force[2]) < 1e-6 for f in last)


def test_a_best_effort_odometry_source_is_named_or_heard(launch, probe):
    # many bridges publish odometry best effort (sensor-data QoS): a reliable subscription
    # never matches it. The controller must say so on /diagnostics, with the way out, and
    # with odom_reliability:=best_effort it must fly it
    from rclpy.qos import qos_profile_sensor_data
    launch('fts_controller', '-r', '__ns:=/be_reliable', '-p', 'sampling:=timer')
    launch('fts_controller', '-r', '__ns:=/be_best', '-p', 'sampling:=timer',
           '-p', 'odom_reliability:=best_effort')
    launch('trajectory_publisher', '-r', '__ns:=/be_best', '-p', 'type:=hover',
           '-p', 'centre:=[0.0,0.0,1.0]')
    node = probe.node
    pubs = [node.create_publisher(Odometry, f'/{ns}/odom', qos_profile_sensor_data)
            for ns in ('be_reliable', 'be_best')]
    cert_sub, certificates = probe.collect(Float64MultiArray, '/be_best/certificate')
    diag_sub, diags = probe.collect(DiagnosticArray, '/diagnostics')
    probe.matched(cert_sub, diag_sub)
    state = State((0.0, 0.0, 1.0), (0.0, 0.0, 0.0))

    def said():
        return [s for a in list(diags) for s in a.status if '/be_reliable' in s.name
                and s.level == DiagnosticStatus.ERROR and 'odom_reliability:=best_effort'
                in s.message]
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and not (said() and len(certificates) > 50):
        for pub in pubs:
            pub.publish(cv.state_to_odometry(state, time.time_ns(), 'odom', 'base_link'))
        time.sleep(0.01)
    assert said(), 'no /diagnostics ERROR naming the incompatible QoS'
    assert 'RELIABILITY' in said()[0].message
    assert len(certificates) > 50                 # the best-effort subscription flies it
