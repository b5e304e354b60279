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
The fault matrix: bad inputs injected into a real fts_controller process.

The test plays plant and trajectory publisher itself, so each fault is injected exactly: a
valid run-up, the faulty message, then valid samples again. For every fault it asserts that
no force is computed from the bad message, that /diagnostics reports ERROR with the reason,
that valid input afterwards is answered again (recovery), and it records the time to
detection in docs/reliability.md.
"""

import math
import os
import time

from conftest import CONFIG, wait_until
from dftc_ros.config import load_params
from dftc_ros.core.laws import law_from
from dftc_ros.core.model import State
from dftc_ros.core.plant import plant_from
from dftc_ros.core.simulate import simulate
from dftc_ros.core.timing import dt_nanoseconds
from dftc_ros.core.trajectory import trajectory_from
from dftc_ros.ros import conversions as cv
from dftc_ros.ros import qos
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from trajectory_msgs.msg import MultiDOFJointTrajectory

pytestmark = pytest.mark.ros

PAPER = os.path.join(CONFIG, 'paper_dt0p01.yaml')
DT = 0.01
DT_NS = dt_nanoseconds(DT)
MAX_THRUST = 100.0
FRAME = 'odom_ned'


class Bench:
    """The probe as plant and trajectory publisher around one controller process."""

    def __init__(self, probe):
        self.probe = probe
        params = load_params(PAPER)
        plant, initial = plant_from(params['lgvi_plant'])
        self.trajectory = trajectory_from(params['trajectory_publisher'])
        self.run = simulate(law_from(params['fts_controller']), plant, self.trajectory,
                            initial, 30.0)
        node = probe.node
        self.odom_pub = node.create_publisher(Odometry, 'odom', qos.CONTROL)
        self.ref_pub = node.create_publisher(MultiDOFJointTrajectory, 'reference', qos.CONTROL)
        self.force_sub, self.forces = probe.collect(WrenchStamped, 'force_setpoint')
        self.diag_sub, self.diags = probe.collect(DiagnosticArray, '/diagnostics')
        self.diag_times = []
        self.k = 0

    def ready(self):
        wait_until(lambda: self.odom_pub.get_subscription_count() > 0
                   and self.ref_pub.get_subscription_count() > 0, 20, 'the controller to match')
        self.probe.matched(self.force_sub, self.diag_sub)

    def reference(self, k, n=5, frame=FRAME):
        return cv.preview_to_trajectory(self.trajectory.preview(k, DT, n), k * DT_NS, DT_NS,
                                        frame)

    def odometry(self, k, stamp_ns=None):
        state = self.run_state(k)
        return cv.state_to_odometry(state, k * DT_NS if stamp_ns is None else stamp_ns,
                                    FRAME, 'base_link_frd')

    def run_state(self, k):
        return State(self.run.position[k], self.run.velocity[k])

    def forces_at(self, stamp_ns):
        return [f for f in list(self.forces) if cv.from_time(f.header.stamp) == stamp_ns]

    def step(self, timeout=10.0):
        """One valid sample: its reference window, then its odometry; wait for the force."""
        k = self.k
        self.ref_pub.publish(self.reference(k))
        self.odom_pub.publish(self.odometry(k))
        wait_until(lambda: self.forces_at(k * DT_NS), timeout, f'the force for k = {k}')
        self.k += 1
        return k

    def statuses(self):
        return [s for array in list(self.diags) for s in array.status]

    def wait_status(self, level, text, since, timeout=10.0):
        def found():
            for status in self.statuses()[since:]:
                if status.level == level and text in status.message:
                    return status
            return None
        return wait_until(found, timeout, f'diagnostics {level!r} containing {text!r}')


@pytest.fixture(scope='module')
def controller(tmp_path_factory):
    from dftc_ros.sim.orchestrate import NodeProcess
    log = tmp_path_factory.mktemp('matrix') / 'fts_controller.log'
    process = NodeProcess('fts_controller', [
        '--ros-args', '--params-file', PAPER, '-p', f'max_thrust:={MAX_THRUST}',
        '-p', 'odom_timeout:=0.5', '-p', 'use_sim_time:=false'],
        log, dict(os.environ, PYTHONUNBUFFERED='1'))
    yield process
    process.stop()
    assert process.proc.poll() is not None, 'fts_controller left behind'
    assert 'Traceback' not in log.read_text()


@pytest.fixture(scope='module')
def bench(controller):
    from conftest import RosProbe
    probe = RosProbe()
    b = Bench(probe)
    b.ready()
    for _ in range(5):
        b.step()
    yield b
    forces = [cv.wrench_to_force(f) for f in list(b.forces)]  # conversions reject NaN/Inf
    assert all(math.sqrt(sum(c * c for c in f)) <= MAX_THRUST * (1 + 1e-12) for f in forces)
    probe.close()


def bad_odometry(mutate):
    def inject(bench):
        k = bench.k
        msg = bench.odometry(k)
        stamp = mutate(msg, bench) or k * DT_NS
        bench.ref_pub.publish(bench.reference(k))
        bench.odom_pub.publish(msg)
        bench.k += 1
        return stamp
    return inject


def set_attr(path, value):
    def mutate(msg, bench):
        *parents, leaf = path.split('.')
        obj = msg
        for name in parents:
            obj = getattr(obj, name)
        setattr(obj, leaf, value)
    return mutate


def backwards(msg, bench):
    stamp = (bench.k - 3) * DT_NS
    msg.header.stamp = cv.to_time(stamp)
    return stamp


def repeat_other_state(msg, bench):
    stamp = (bench.k - 1) * DT_NS
    msg.header.stamp = cv.to_time(stamp)
    msg.pose.pose.position.x += 0.5
    return stamp


def off_grid(msg, bench):
    stamp = bench.k * DT_NS + 3_000_000
    msg.header.stamp = cv.to_time(stamp)
    return stamp


def truncated_odometry(bench):
    """odom_k's bytes cut short: not a message of its type at all (the stamp survives)."""
    from rclpy.serialization import serialize_message
    k = bench.k
    bench.ref_pub.publish(bench.reference(k))
    bench.odom_pub.publish(serialize_message(bench.odometry(k))[:40])
    bench.k += 1
    return k * DT_NS


def truncated_reference(bench):
    from rclpy.serialization import serialize_message
    bench.ref_pub.publish(serialize_message(bench.reference(bench.k))[:60])


def bad_reference(mutate, n=5):
    def inject(bench):
        k = bench.k
        msg = bench.reference(k, n)
        mutate(msg)
        bench.ref_pub.publish(msg)
        return None  # a bad reference yields no force of its own to look for
    return inject


def point_attr(index, path, value):
    def mutate(msg):
        obj = msg.points[index]
        *parents, leaf = path.split('.')
        for name in parents:
            obj = obj[int(name)] if name.isdigit() else getattr(obj, name)
        setattr(obj, leaf, value)
    return mutate


def shift_point_time(msg):
    msg.points[1].time_from_start.nanosec += 3_000_000


def set_frame(msg):
    msg.header.frame_id = 'map'


INPUT_FAULTS = [
    ('odometry position NaN', bad_odometry(set_attr('pose.pose.position.y', math.nan)),
     'odometry position is not finite'),
    ('odometry velocity +Inf', bad_odometry(set_attr('twist.twist.linear.z', math.inf)),
     'odometry twist is not finite'),
    ('odometry position absurd (2e4 m)',
     bad_odometry(set_attr('pose.pose.position.x', 2e4)), 'exceeds the limit 10000'),
    ('odometry speed absurd (2e3 m/s)',
     bad_odometry(set_attr('twist.twist.linear.x', 2e3)), 'exceeds the limit 1000'),
    ('odometry in the wrong frame_id', bad_odometry(set_attr('header.frame_id', 'map')),
     "frame_id 'map' is not the world frame"),
    ('odometry without frame_id', bad_odometry(set_attr('header.frame_id', '')),
     "frame_id '' is not the world frame"),
    ('odometry quaternion all zero', bad_odometry(set_attr('pose.pose.orientation.w', 0.0)),
     'not a unit quaternion'),
    ('odometry quaternion NaN',
     bad_odometry(set_attr('pose.pose.orientation.x', math.nan)), 'not a unit quaternion'),
    ('odometry stamp goes backwards', bad_odometry(backwards), 'went backwards'),
    ('odometry stamp repeats with another state', bad_odometry(repeat_other_state),
     'repeats with another state'),
    ('odometry stamp off the Δt grid', bad_odometry(off_grid), 'not on the Δt'),
    ('odometry bytes cut short (40 of ~700)', truncated_odometry,
     '40 bytes that are not a nav_msgs/msg/Odometry'),
    ('reference position NaN',
     bad_reference(point_attr(2, 'transforms.0.translation.x', math.nan)),
     'reference point 2 position is not finite'),
    ('reference velocity -Inf',
     bad_reference(point_attr(1, 'velocities.0.linear.y', -math.inf)),
     'reference point 1 velocity is not finite'),
    ('reference position absurd (1e9 m)',
     bad_reference(point_attr(0, 'transforms.0.translation.z', 1e9)), 'exceeds the limit'),
    ('reference in the wrong frame_id', bad_reference(set_frame),
     "frame_id 'map' is not the world frame"),
    ('reference preview too short (2 points)', bad_reference(lambda m: None, n=2),
     '2 points; the discrete law needs 3'),
    ('reference with no points', bad_reference(lambda m: None, n=0), '0 points'),
    ('reference bytes cut short (60)', truncated_reference,
     '60 bytes that are not a trajectory_msgs/msg/MultiDOFJointTrajectory'),
]


@pytest.mark.parametrize('fault, inject, reason', INPUT_FAULTS, ids=[f[0] for f in INPUT_FAULTS])
def test_bad_input_never_reaches_the_actuator(bench, fault_matrix, fault, inject, reason):
    bench.step()
    seen = len(bench.statuses())
    before = {cv.from_time(f.header.stamp) for f in list(bench.forces)}
    sent = time.monotonic()
    stamp = inject(bench)
    bench.wait_status(DiagnosticStatus.ERROR, reason, seen)
    detected = time.monotonic() - sent
    seen = len(bench.statuses())
    recovered = [bench.step() for _ in range(2)]  # valid input is answered again ...
    bench.wait_status(DiagnosticStatus.OK, 'tracking', seen)  # ... and reported OK
    if stamp is not None:  # no force was computed from the bad odometry
        expected = 1 if stamp in before else 0
        assert len(bench.forces_at(stamp)) == expected, fault
    if stamp is None:
        outcome = (f'dropped, ERROR "{reason}"; the preview already held serves the next '
                   f'samples, OK again at k = {recovered[0]}')
    else:
        outcome = (f'rejected, ERROR "{reason}"; no force from it; answered again at '
                   f'k = {recovered[0]}')
    fault_matrix.add('input', fault, detected, outcome)


def test_diagnostics_report_latency_from_reception_and_processing(bench):
    seen = len(bench.statuses())
    for _ in range(3):
        bench.step()

    def reported():
        for status in bench.statuses()[seen:]:
            values = {v.key: float(v.value) for v in status.values if v.key.endswith('_us')}
            if len(values) == 4:
                return values
        return None
    values = wait_until(reported, 10.0, 'a report with the latency figures')
    # each sample's processing (law call -> publish) lies inside its latency (DDS reception
    # -> publish), so every quantile of the one is at most that of the other
    assert 0 < values['processing_p50_us'] <= values['latency_p50_us']
    assert values['processing_p99_us'] <= values['latency_p99_us']


def test_lost_sample_is_noticed_and_not_bridged(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    bench.k += 1  # sample k is lost on the way
    sent = time.monotonic()
    k = bench.step()
    status = bench.wait_status(DiagnosticStatus.WARN, 'sample gap', seen)
    detected = time.monotonic() - sent
    assert f'{k * DT:.6f}' in status.message
    fault_matrix.add('timing', 'one odometry sample lost (k and k+2 arrive)', detected,
                     'WARN "sample gap"; 𝒱_{k+2} - 𝒱_k is not taken as one step')


def test_stale_odometry_enters_the_failsafe_and_recovers(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    count = len(bench.forces)
    stopped = time.monotonic()
    status = bench.wait_status(DiagnosticStatus.ERROR, 'stale odometry', seen, timeout=5.0)
    detected = time.monotonic() - stopped
    age = float(status.message.split('none valid for ')[1].split(' s')[0])
    wait_until(lambda: len(bench.forces) > count + 3, 5.0, 'failsafe forces')
    failsafe = [cv.wrench_to_force(f) for f in list(bench.forces)[count:]]
    hover = (0.0, 0.0, -4.0 * 9.81)  # hold = -m g, paper gravity +9.81 e3
    assert all(f == pytest.approx(hover) for f in failsafe)
    assert age >= 0.5  # not before odom_timeout (the message rounds to 10 ms)
    seen = len(bench.statuses())
    bench.step()
    bench.wait_status(DiagnosticStatus.OK, 'recovered', seen)
    fault_matrix.add('timing', 'odometry stops (stale, odom_timeout 0.5 s)', detected,
                     'ERROR "stale odometry"; failsafe hold = -m g every Δt; recovered on the '
                     'next valid sample')


# -- streams and time (issue 10, A): the controller never falls silent ------------------------

def failsafe_forces(bench, count):
    hover = (0.0, 0.0, -4.0 * 9.81)
    wait_until(lambda: len(bench.forces) > count + 3, 5.0, 'failsafe forces')
    return all(cv.wrench_to_force(f).tolist() == pytest.approx(hover)
               for f in list(bench.forces)[count + 1:])


def test_reference_loss_enters_the_failsafe_and_recovers(bench, fault_matrix):
    bench.step()
    seen, count = len(bench.statuses()), len(bench.forces)
    stopped = time.monotonic()
    for _ in range(80):             # odometry goes on, the reference does not (0.8 s)
        bench.odom_pub.publish(bench.odometry(bench.k + 5))
        bench.k += 1
        time.sleep(0.01)
        if bench.statuses()[seen:] and bench.statuses()[-1].level == DiagnosticStatus.ERROR:
            break
    status = bench.wait_status(DiagnosticStatus.ERROR, 'no reference for t_k', seen)
    detected = time.monotonic() - stopped
    assert 'reference_timeout 0.5 s' in status.message and 'failsafe hold' in status.message
    assert failsafe_forces(bench, count)
    seen = len(bench.statuses())
    bench.k += 5
    bench.step()
    bench.wait_status(DiagnosticStatus.OK, 'recovered', seen)
    fault_matrix.add('stream', 'reference stops while odometry flows (trajectory publisher '
                     'killed)', detected, 'ERROR "no reference for t_k ... (reference_timeout '
                     '0.5 s)"; failsafe hold = -m g every Δt; recovered on the next window')


def test_a_single_far_future_stamp_is_refused_without_poisoning_the_stream(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    sent = time.monotonic()
    k = bench.k
    bench.odom_pub.publish(bench.odometry(k, stamp_ns=(k + 10**8) * DT_NS))   # 1e6 s ahead
    bench.wait_status(DiagnosticStatus.ERROR, 's ahead of the stream', seen)
    detected = time.monotonic() - sent
    seen = len(bench.statuses())
    assert bench.step() == k          # the very next valid sample is answered
    bench.wait_status(DiagnosticStatus.OK, 'tracking', seen)
    assert not bench.forces_at((k + 10**8) * DT_NS)
    fault_matrix.add('timing', 'one odometry stamped 1e6 s ahead', detected,
                     'rejected, ERROR "... s ahead of the stream"; the next valid sample is '
                     'answered at once (no failsafe, no restart)')


def test_a_reset_of_the_clock_restarts_the_recursion(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    sent = time.monotonic()
    bench.k = 0
    bench.ref_pub.publish(bench.reference(0))
    bench.odom_pub.publish(bench.odometry(0))       # refused: far behind the stream
    bench.wait_status(DiagnosticStatus.ERROR, 'went backwards', seen)
    bench.odom_pub.publish(bench.odometry(0))       # re-sent, as the lockstep plant does
    bench.wait_status(DiagnosticStatus.WARN, 'time jumped back', seen)
    detected = time.monotonic() - sent
    bench.step()                                    # k = 0: its window comes again
    seen = len(bench.statuses())
    bench.step()
    bench.step()
    bench.wait_status(DiagnosticStatus.OK, 'tracking', seen)
    fault_matrix.add('timing', 'simulator reset: stamps go back to 0', detected,
                     'first sample refused, the next one continues it: WARN "time jumped '
                     'back", the recursion restarts at t = 0 and tracks again')


def test_duplicate_reference_times_are_refused(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    msg = bench.reference(bench.k)
    msg.points[2].time_from_start = msg.points[1].time_from_start
    msg.points[2].transforms[0].translation.x += 50.0
    sent = time.monotonic()
    bench.ref_pub.publish(msg)
    bench.wait_status(DiagnosticStatus.ERROR, 'is a duplicate of point 1', seen)
    detected = time.monotonic() - sent
    bench.step()
    fault_matrix.add('input', 'reference with two points for one t (the second 50 m off)',
                     detected, 'rejected, ERROR "reference point 2 ... is a duplicate of point '
                     '1: the times of a trajectory must increase"')


def test_a_reference_beyond_the_thrust_limit_is_reported(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    k = bench.k
    msg = bench.reference(k, 8)
    for point in msg.points:              # 60 m/s² sideways: m‖a_d - g‖ ≈ 243 N > 100 N
        point.accelerations[0].linear.x = 60.0
    sent = time.monotonic()
    bench.ref_pub.publish(msg)
    bench.odom_pub.publish(bench.odometry(k))
    status = bench.wait_status(DiagnosticStatus.WARN, 'the reference demands up to', seen)
    detected = time.monotonic() - sent
    assert 'above the thrust limit 100.0 N' in status.message
    bench.k += 1
    for _ in range(8):
        bench.step()
    fault_matrix.add('input', 'reference demanding 243 N of a 100 N vehicle', detected,
                     'WARN "the reference demands up to 243.0 N ... above the thrust limit '
                     '100.0 N"; forces clipped to max_thrust')


def test_a_tracking_error_beyond_its_limit_is_an_error(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    k = bench.k
    msg = bench.odometry(k)
    msg.pose.pose.position.x += 8.0       # max_position_error 5 m
    bench.ref_pub.publish(bench.reference(k))
    sent = time.monotonic()
    bench.odom_pub.publish(msg)
    status = bench.wait_status(DiagnosticStatus.ERROR, 'exceeds max_position_error 5 m', seen)
    detected = time.monotonic() - sent
    assert 'the vehicle is being lost' in status.message
    bench.k += 1
    fault_matrix.add('divergence', 'the vehicle 8 m off its reference', detected,
                     'ERROR "tracking error 8 m exceeds max_position_error 5 m"; the law keeps '
                     'commanding')
    bench.k += 60                         # away from that state: a clean restart
    seen = len(bench.statuses())
    for _ in range(3):
        bench.step()
    bench.wait_status(DiagnosticStatus.OK, 'tracking', seen)


def test_child_frame_id_says_which_frame_the_twist_is_in(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    k = bench.k
    msg = bench.odometry(k)
    msg.child_frame_id = ''
    bench.ref_pub.publish(bench.reference(k))
    bench.odom_pub.publish(msg)
    bench.wait_status(DiagnosticStatus.ERROR, 'child_frame_id is empty', seen)
    fault_matrix.add('input', 'odometry with an empty child_frame_id', None,
                     'rejected, ERROR "the frame of its twist is unknown"')
    # a twist given in the world frame is taken as it is: a yawed vehicle flies the same
    bench.k += 1
    k = bench.k
    msg = bench.odometry(k)
    msg.child_frame_id = FRAME
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(0.5), math.cos(0.5)
    bench.ref_pub.publish(bench.reference(k))
    bench.odom_pub.publish(msg)
    wait_until(lambda: bench.forces_at(k * DT_NS), 10, 'the force of a world-frame twist')
    bench.k += 1
    bench.step()       # and the stream goes on with body-frame twists


def test_diagnostics_stay_a_few_per_second_at_ten_times_the_rate(bench):
    bench.step()
    start = len(bench.diags)
    began = time.monotonic()
    for _ in range(300):                 # 300 samples as fast as they go
        bench.ref_pub.publish(bench.reference(bench.k))
        bench.odom_pub.publish(bench.odometry(bench.k))
        bench.k += 1
    bench.step()
    elapsed = time.monotonic() - began
    sent = len(bench.diags) - start
    assert sent <= 12 * elapsed + 3, f'{sent} /diagnostics in {elapsed:.2f} s'
    # the burst outran the controller: its answers came later than Δt, and it said so
    assert any(status.level == DiagnosticStatus.WARN and 'answered late' in status.message
               for array in list(bench.diags)[start:] for status in array.status)
    for _ in range(100):                 # and at the sample rate again, it clears
        bench.step()
    wait_until(lambda: bench.statuses()[-1].level == DiagnosticStatus.OK, 5, 'OK again')


def test_a_clock_that_does_not_move_cannot_hide_lost_odometry(launch, probe, fault_matrix):
    # use_sim_time with no /clock at all: the node clock stays at 0
    ns = '/nosim'
    launch('fts_controller', '--params-file', PAPER, '-r', f'__ns:={ns}',
           '-p', 'use_sim_time:=true')
    node = probe.node
    odom_pub = node.create_publisher(Odometry, f'{ns}/odom', qos.CONTROL)
    ref_pub = node.create_publisher(MultiDOFJointTrajectory, f'{ns}/reference', qos.CONTROL)
    force_sub, forces = probe.collect(WrenchStamped, f'{ns}/force_setpoint')
    diag_sub, diags = probe.collect(DiagnosticArray, '/diagnostics')
    wait_until(lambda: odom_pub.get_subscription_count() and ref_pub.get_subscription_count(),
               20, 'the controller to match')
    probe.matched(force_sub, diag_sub)
    params = load_params(PAPER)
    trajectory = trajectory_from(params['trajectory_publisher'])
    _, initial = plant_from(params['lgvi_plant'])
    ref_pub.publish(cv.preview_to_trajectory(trajectory.preview(0, DT, 50), 0, DT_NS, FRAME))
    for k in range(3):
        odom_pub.publish(cv.state_to_odometry(initial, k * DT_NS, FRAME, 'base_link_frd'))
        wait_until(lambda: any(cv.from_time(f.header.stamp) == k * DT_NS for f in list(forces)),
                   10, f'the force for k = {k}')
    stopped = time.monotonic()

    def stale():
        return [s for a in list(diags) for s in a.status
                if ns in s.name and 'stale odometry' in s.message]
    status = wait_until(stale, 5.0, 'a stale-odometry ERROR')[0]
    detected = time.monotonic() - stopped
    assert status.level == DiagnosticStatus.ERROR
    assert 'on the steady clock' in status.message and 'has not moved' in status.message
    fault_matrix.add('timing', 'odometry stops, use_sim_time true and no /clock (the node '
                     'clock never moves)', detected, 'ERROR "stale odometry ... on the steady '
                     'clock ... the node clock has not moved since"; failsafe hold')


def test_reference_points_off_the_grid_are_interpolated(bench, fault_matrix):
    bench.step()
    k = bench.k
    start = k * DT_NS + 3_000_000              # a trajectory on a grid of its own, 3 ms off
    points = tuple(bench.trajectory.sample((start + i * DT_NS) * 1e-9) for i in range(8))
    bench.ref_pub.publish(cv.preview_to_trajectory(points, start, DT_NS, FRAME))
    bench.odom_pub.publish(bench.odometry(k))
    wait_until(lambda: bench.forces_at(k * DT_NS), 10, 'the force from an off-grid reference')
    force = cv.wrench_to_force(bench.forces_at(k * DT_NS)[0])
    # the same force as from the on-grid preview, to the quintic segment's accuracy
    assert force == pytest.approx(bench.run.force[k], rel=1e-9, abs=1e-9)
    bench.k += 1
    bench.step()
    wait_until(lambda: bench.statuses()[-1].level == DiagnosticStatus.OK, 5, 'status OK')
    fault_matrix.add('input', "reference on a grid of its own, 3 ms off the controller's",
                     None, 'accepted: points carry their own times (time_from_start); b_d at '
                     't_k+1, t_k+2 from the quintic segment between them; the force equals the '
                     'on-grid one to 1e-9')


def test_accel_setpoint_is_the_force_as_an_acceleration(bench):
    from geometry_msgs.msg import Vector3Stamped
    sub, accels = bench.probe.collect(Vector3Stamped, 'accel_setpoint')
    bench.probe.matched(sub)
    k = bench.step()
    wait_until(lambda: [a for a in list(accels) if cv.from_time(a.header.stamp) == k * DT_NS],
               10, 'the acceleration setpoint of k')
    accel = [a for a in list(accels) if cv.from_time(a.header.stamp) == k * DT_NS][0]
    force = cv.wrench_to_force(bench.forces_at(k * DT_NS)[0])
    assert accel.header.frame_id == FRAME
    expected = force / 4.0 + (0.0, 0.0, 9.81)              # a = F/m + g (paper: +g e3)
    assert [accel.vector.x, accel.vector.y, accel.vector.z] == pytest.approx(expected.tolist(),
                                                                             rel=1e-15)


def test_use_sim_time_switched_on_live_does_not_disable_the_watchdog(bench, fault_matrix):
    # the last test of the module: it leaves the controller on a clock that never moves
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(bench.probe.node, 'fts_controller')
    assert client.wait_for_services(10.0)
    future = client.set_parameters([Parameter('use_sim_time', value=True)])
    wait_until(future.done, 10, 'the parameter set')
    assert future.result().results[0].successful
    bench.step()                      # no /clock: from here the node clock stands still
    seen = len(bench.statuses())
    stopped = time.monotonic()
    status = bench.wait_status(DiagnosticStatus.ERROR, 'stale odometry', seen)
    detected = time.monotonic() - stopped
    assert 'on the steady clock' in status.message
    fault_matrix.add('timing', 'use_sim_time switched on live (no /clock), then odometry '
                     'stops', detected, 'ERROR "stale odometry ... on the steady clock"; '
                     'failsafe hold')
