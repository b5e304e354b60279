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
The fault matrix in-process: bad inputs through the controller's own path, on fake clocks.

Each message is made as a ROS message, serialised to the CDR bytes DDS would carry and handed
to ``dftc_ros.ros.inputs`` (what fts_controller's callbacks call) with the node's clock
readings; the watchdog looks as the node's timer does, 10 ms of fake steady time apart. So
every row whose subject is not DDS or the operating system is tried on the node's path with
no process, no sleep, and a detection time read off the fake clock (docs/reliability.md).
The rows that need a process (a clock that does not move, a parameter set over ROS, matching)
stay in test_ros_fault_matrix.py.
"""

import functools
import math
import os

from conftest import CONFIG
from dftc_ros.config import load_params
from dftc_ros.core.controller import ControllerLoop
from dftc_ros.core.laws import law_from
from dftc_ros.core.model import State
from dftc_ros.core.monitor import ERROR, OK, WARN
from dftc_ros.core.plant import plant_from
from dftc_ros.core.simulate import simulate
from dftc_ros.core.timing import dt_nanoseconds
from dftc_ros.core.trajectory import ReferencePoint, trajectory_from
from dftc_ros.ros import conversions as cv
from dftc_ros.ros import inputs
import numpy as np
import pytest
from rclpy.serialization import serialize_message

PAPER = os.path.join(CONFIG, 'paper_dt0p01.yaml')
DT = 0.01
DT_NS = dt_nanoseconds(DT)
MS = 1_000_000
MAX_THRUST = 100.0
FRAME = 'odom_ned'
EPOCH = 1_797_000_000 * 10**9   # the node clock: wall time (use_sim_time false)


@functools.cache
def reference_run():
    """Return the offline run the bench's odometry comes from (30 s of the paper's helix)."""
    params = load_params(PAPER)
    plant, initial = plant_from(params['lgvi_plant'])
    return simulate(law_from(params['fts_controller']), plant,
                    trajectory_from(params['trajectory_publisher']), initial, 30.0)


class Bench:
    """The controller's loop between a fake plant and a fake trajectory publisher."""

    def __init__(self, **changes):
        params = load_params(PAPER)
        settings = params['fts_controller'].changed(
            {'max_thrust': MAX_THRUST, 'odom_timeout': 0.5, **changes})
        self.loop = ControllerLoop(settings, law_from(settings))
        self.trajectory = trajectory_from(params['trajectory_publisher'])
        self.run = reference_run()
        self.steady = 10**9
        self.commands, self.statuses, self.sequence = [], [], {}
        self.k = 0
        for _ in range(5):
            self.step()

    def clocks(self):
        return EPOCH + self.steady, self.steady

    def take(self, commands):
        self.commands += commands
        self.statuses += self.loop.diagnostics(self.steady)
        return commands

    def send_odometry(self, msg, source='ours'):
        """Odometry as its publisher ``source`` sends it (its own sequence numbers)."""
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        self.steady += MS
        return self.take(inputs.odometry(self.loop, data, *self.clocks(), 0,
                                         self.numbered(('odom', source))))

    def send_reference(self, msg, source='ours'):
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        self.steady += MS
        return self.take(inputs.reference(self.loop, data, *self.clocks(),
                                          self.numbered(('reference', source))))

    def numbered(self, publisher) -> int:
        """Return the next publication sequence number of ``publisher`` (1, 2, 3, ...)."""
        self.sequence[publisher] = self.sequence.get(publisher, 0) + 1
        return self.sequence[publisher]

    def look(self, seconds: float):
        """Let the watchdog look for ``seconds`` of steady time, as the node's timer does."""
        end = self.steady + round(seconds * 1e9)
        while self.steady < end:
            self.steady += 10 * MS
            self.take(self.loop.watch(*self.clocks()))

    def reference(self, k, n=5, frame=FRAME):
        return cv.preview_to_trajectory(self.trajectory.preview(k, DT, n), k * DT_NS, DT_NS,
                                        frame)

    def odometry(self, k, stamp_ns=None):
        state = State(self.run.position[k], self.run.velocity[k])
        return cv.state_to_odometry(state, k * DT_NS if stamp_ns is None else stamp_ns,
                                    FRAME, 'base_link_frd')

    def forces_at(self, stamp_ns):
        return [c for c in self.commands if c.stamp == stamp_ns and c.kind != 'repeat']

    def step(self):
        """One valid sample: its reference window, then its odometry; its force."""
        k = self.k
        self.send_reference(self.reference(k))
        self.send_odometry(self.odometry(k))
        assert self.forces_at(k * DT_NS), f'no force for k = {k}: {self.loop.status}'
        self.k += 1
        return k

    def wait_status(self, level, text, since, seconds=2.0):
        """Return the first status from ``since`` of ``level`` holding ``text``; look meanwhile."""
        for _ in range(round(seconds / 0.01) + 1):
            for status in self.statuses[since:]:
                if status.level == level and text in status.message:
                    return status
            self.look(0.01)
        pytest.fail(f'no status {level} containing {text!r}: '
                    f'{[(s.level, s.message[:60]) for s in self.statuses[since:]]}')


@pytest.fixture
def bench():
    bench = Bench()
    yield bench
    forces = [c.force for c in bench.commands]
    assert all(math.isfinite(x) for f in forces for x in f)
    assert all(math.sqrt(sum(c * c for c in f)) <= MAX_THRUST * (1 + 1e-12) for f in forces)


def bad_odometry(mutate):
    def inject(bench):
        k = bench.k
        msg = bench.odometry(k)
        stamp = mutate(msg, bench) or k * DT_NS
        bench.send_reference(bench.reference(k))
        bench.send_odometry(msg)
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
    k = bench.k
    bench.send_reference(bench.reference(k))
    bench.send_odometry(serialize_message(bench.odometry(k))[:40])
    bench.k += 1
    return k * DT_NS


def truncated_reference(bench):
    bench.send_reference(serialize_message(bench.reference(bench.k))[:60])


def bad_reference(mutate, n=5):
    def inject(bench):
        msg = bench.reference(bench.k, n)
        mutate(msg)
        bench.send_reference(msg)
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


def since(bench, t0):
    """Fake steady seconds since ``t0`` (ns)."""
    return (bench.steady - t0) * 1e-9


@pytest.mark.parametrize('fault, inject, reason', INPUT_FAULTS, ids=[f[0] for f in INPUT_FAULTS])
def test_bad_input_never_reaches_the_actuator(bench, fault_matrix, fault, inject, reason):
    bench.step()
    seen = len(bench.statuses)
    before = {c.stamp for c in bench.commands}
    sent = bench.steady
    stamp = inject(bench)
    bench.wait_status(ERROR, reason, seen)
    detected = since(bench, sent)
    seen = len(bench.statuses)
    recovered = [bench.step() for _ in range(2)]   # valid input is answered again ...
    bench.wait_status(OK, 'tracking', seen)        # ... and reported OK
    if stamp is not None:                          # no force was computed from the bad odometry
        assert len(bench.forces_at(stamp)) == (1 if stamp in before else 0), fault
        outcome = (f'rejected, ERROR "{reason}"; no force from it; answered again at '
                   f'k = {recovered[0]}')
    else:
        outcome = (f'dropped, ERROR "{reason}"; the preview already held serves the next '
                   f'samples, OK again at k = {recovered[0]}')
    fault_matrix.add('input', fault, detected, outcome)


def test_lost_sample_is_noticed_and_not_bridged(bench, fault_matrix):
    seen = len(bench.statuses)
    bench.k += 1                                   # sample k is lost on the way
    sent = bench.steady
    k = bench.step()
    status = bench.wait_status(WARN, 'sample gap', seen)
    assert status.values['t'] == pytest.approx(k * DT)
    fault_matrix.add('timing', 'one odometry sample lost (k and k+2 arrive)',
                     since(bench, sent), 'WARN "sample gap"; 𝒱_{k+2} - 𝒱_k is not taken as one '
                     'step')


def test_stale_odometry_enters_the_failsafe_and_recovers(bench, fault_matrix):
    seen, count, stopped = len(bench.statuses), len(bench.commands), bench.steady
    status = bench.wait_status(ERROR, 'stale odometry', seen)
    detected = since(bench, stopped)
    assert 0.5 <= detected < 0.6                   # two looks past odom_timeout
    bench.look(0.1)
    failsafe = bench.commands[count:]
    assert len(failsafe) >= 5 and {c.kind for c in failsafe} == {'failsafe'}
    assert all(c.force.tolist() == pytest.approx((0.0, 0.0, -4.0 * 9.81)) for c in failsafe)
    last = bench.commands[count - 1].stamp          # one stamp, one force
    assert all(c.stamp > last for c in failsafe)
    assert 'failsafe hold' in status.message
    seen = len(bench.statuses)
    bench.step()
    bench.wait_status(OK, 'recovered', seen)
    fault_matrix.add('timing', 'odometry stops (stale, odom_timeout 0.5 s)', detected,
                     'ERROR "stale odometry"; failsafe hold = -m g every Δt, stamped after '
                     'every stamp sent; recovered on the next valid sample')


def test_reference_loss_enters_the_failsafe_and_recovers(bench, fault_matrix):
    seen, count, stopped = len(bench.statuses), len(bench.commands), bench.steady
    while bench.loop.status.level != ERROR:        # odometry goes on, the reference does not
        bench.send_odometry(bench.odometry(bench.k))
        bench.k += 1
        bench.look(0.01)
        assert since(bench, stopped) < 2.0
    status = bench.wait_status(ERROR, 'no reference for t_k', seen)
    assert status.values['waiting_t'] >= status.values['last_answered_t']
    detected = since(bench, stopped)
    assert 'reference_timeout 0.5 s' in status.message and 'failsafe hold' in status.message
    failsafe = [c for c in bench.commands[count:] if c.kind == 'failsafe']
    assert failsafe and all(
        c.force.tolist() == pytest.approx((0.0, 0.0, -4.0 * 9.81)) for c in failsafe)
    # the failsafe answered the samples that waited: those stamps get no second force
    stamps = [c.stamp for c in bench.commands if c.kind != 'repeat']
    assert len(stamps) == len(set(stamps))
    seen = len(bench.statuses)
    bench.step()
    bench.wait_status(OK, 'recovered', seen)
    fault_matrix.add('stream', 'reference stops while odometry flows (trajectory publisher '
                     'killed)', detected, 'ERROR "no reference for t_k (the value '
                     'waiting_t) within reference_timeout 0.5 s"; failsafe hold = -m g for each '
                     'sample that waited, Δt apart; recovered on the next window')


def test_a_single_far_future_stamp_is_refused_without_poisoning_the_stream(bench, fault_matrix):
    seen, sent, k = len(bench.statuses), bench.steady, bench.k
    bench.send_odometry(bench.odometry(k, stamp_ns=(k + 10**8) * DT_NS))   # 1e6 s ahead
    bench.wait_status(ERROR, 'ahead of the stream', seen)
    detected = since(bench, sent)
    seen = len(bench.statuses)
    assert bench.step() == k                       # the very next valid sample is answered
    bench.wait_status(OK, 'tracking', seen)
    assert not bench.forces_at((k + 10**8) * DT_NS)
    fault_matrix.add('timing', 'one odometry stamped 1e6 s ahead', detected,
                     'rejected, ERROR "... s ahead of the stream"; the next valid sample is '
                     'answered at once (no failsafe, no restart)')


def test_a_reset_of_the_clock_restarts_the_recursion(bench, fault_matrix):
    seen, sent = len(bench.statuses), bench.steady
    bench.k = 0
    bench.send_reference(bench.reference(0))
    bench.send_odometry(bench.odometry(0))          # refused: far behind the stream
    bench.wait_status(ERROR, 'went backwards', seen)
    bench.look(0.25)
    bench.send_odometry(bench.odometry(0))          # re-sent, as the lockstep plant does
    bench.wait_status(WARN, 'time jumped back', seen)
    detected = since(bench, sent)
    bench.k = 1
    seen = len(bench.statuses)
    bench.step()
    bench.step()
    bench.wait_status(OK, 'tracking', seen)
    fault_matrix.add('timing', 'simulator reset: stamps go back to 0', detected,
                     'first sample refused, the re-sent one continues it: WARN "time jumped '
                     'back", the recursion restarts at t = 0 and tracks again')


def test_duplicate_reference_times_are_refused(bench, fault_matrix):
    seen, sent = len(bench.statuses), bench.steady
    msg = bench.reference(bench.k)
    msg.points[2].time_from_start = msg.points[1].time_from_start
    msg.points[2].transforms[0].translation.x += 50.0
    bench.send_reference(msg)
    bench.wait_status(ERROR, 'is a duplicate of point 1', seen)
    fault_matrix.add('input', 'reference with two points for one t (the second 50 m off)',
                     since(bench, sent), 'rejected, ERROR "reference point 2 ... is a duplicate '
                     'of point 1: the times of a trajectory must increase"')
    bench.step()


def test_a_reference_beyond_the_thrust_limit_is_reported(bench, fault_matrix):
    seen, sent, k = len(bench.statuses), bench.steady, bench.k
    msg = bench.reference(k, 8)
    for point in msg.points:               # 60 m/s² sideways: m‖a_d - g‖ ≈ 243 N > 100 N
        point.accelerations[0].linear.x = 60.0
    bench.send_reference(msg)
    bench.send_odometry(bench.odometry(k))
    status = bench.wait_status(WARN, 'the reference demands up to', seen)
    assert 'above the thrust limit 100.0 N' in status.message
    fault_matrix.add('input', 'reference demanding 243 N of a 100 N vehicle',
                     since(bench, sent), 'WARN "the reference demands up to 243.0 N ... above '
                     'the thrust limit 100.0 N"; forces clipped to max_thrust')


def test_a_tracking_error_beyond_its_limit_is_an_error(bench, fault_matrix):
    seen, sent, k = len(bench.statuses), bench.steady, bench.k
    msg = bench.odometry(k)
    msg.pose.pose.position.x += 8.0        # max_position_error 5 m
    bench.send_reference(bench.reference(k))
    bench.send_odometry(msg)
    status = bench.wait_status(ERROR, 'exceeds max_position_error 5 m', seen)
    assert 'the vehicle is being lost' in status.message
    assert bench.forces_at(k * DT_NS)      # the law keeps commanding
    fault_matrix.add('divergence', 'the vehicle 8 m off its reference', since(bench, sent),
                     'ERROR "tracking error (the value position_error) exceeds max_position_error '
                     '5 m", position_error 8 m; the law keeps '
                     'commanding')


def test_child_frame_id_says_which_frame_the_twist_is_in(bench, fault_matrix):
    seen, k = len(bench.statuses), bench.k
    msg = bench.odometry(k)
    msg.child_frame_id = ''
    bench.send_reference(bench.reference(k))
    bench.send_odometry(msg)
    bench.wait_status(ERROR, 'child_frame_id is empty', seen)
    fault_matrix.add('input', 'odometry with an empty child_frame_id', None,
                     'rejected, ERROR "the frame of its twist is unknown"')
    # a twist given in the world frame is taken as it is: a yawed vehicle flies the same
    bench.k = k = k + 1
    msg = bench.odometry(k)
    msg.child_frame_id = FRAME
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(0.5), math.cos(0.5)
    bench.send_reference(bench.reference(k))
    bench.send_odometry(msg)
    assert bench.forces_at(k * DT_NS)
    bench.k += 1
    bench.step()                           # and the stream goes on with body-frame twists


def test_diagnostics_stay_a_few_per_second_at_ten_times_the_rate(bench):
    start, began = len(bench.statuses), bench.steady
    for _ in range(300):                   # 300 samples in 0.3 s: a new t_k every sample
        bench.step()
        bench.steady += MS
    assert len(bench.statuses) - start <= 12 * since(bench, began) + 3


def test_reference_points_off_the_grid_are_interpolated(bench, fault_matrix):
    k = bench.k
    start = k * DT_NS + 3_000_000          # a trajectory on a grid of its own, 3 ms off
    points = tuple(bench.trajectory.sample((start + i * DT_NS) * 1e-9) for i in range(8))
    bench.send_reference(cv.preview_to_trajectory(points, start, DT_NS, FRAME))
    bench.send_odometry(bench.odometry(k))
    [command] = bench.forces_at(k * DT_NS)
    # the same force as from the on-grid preview, to the quintic segment's accuracy
    assert command.force == pytest.approx(bench.run.force[k], rel=1e-9, abs=1e-9)
    fault_matrix.add('input', "reference on a grid of its own, 3 ms off the controller's",
                     None, 'accepted: points carry their own times (time_from_start); b_d at '
                     't_k+1, t_k+2 from the quintic segment between them; the force equals the '
                     'on-grid one to 1e-9')


def test_accel_setpoint_is_the_force_as_an_acceleration(bench):
    k = bench.step()
    [command] = bench.forces_at(k * DT_NS)
    expected = command.force / 4.0 + (0.0, 0.0, 9.81)     # a = F/m + g (paper: +g e3)
    assert command.acceleration.tolist() == pytest.approx(expected.tolist(), rel=1e-15)


@pytest.mark.parametrize('topic', ['odom', 'reference'])
def test_a_second_source_is_ignored_and_named_until_it_leaves(bench, fault_matrix, topic):
    # issue 19: beside the real source, another publisher (a misconfigured bridge, a spoofer:
    # a vehicle standing at (5, 5, 5), or a reference there) for 0.5 s; the loop keeps to the
    # source it flies on, says ERROR naming the publishers, and the forces are those of the run
    bench.loop.publishers[topic if topic == 'reference' else 'odometry'] = '/bridge, /plant'
    seen, sent = len(bench.statuses), bench.steady
    for _ in range(50):
        k = bench.k
        if topic == 'odom':
            spoof = cv.state_to_odometry(State((5.0, 5.0, 5.0), (0.0, 0.0, 0.0)), k * DT_NS,
                                         FRAME, 'base_link_frd')
            bench.send_odometry(spoof, source='spoofer')
        else:
            points = tuple(ReferencePoint(np.full(3, 5.0)) for _ in range(5))
            bench.send_reference(cv.preview_to_trajectory(points, k * DT_NS, DT_NS, FRAME),
                                 source='spoofer')
        bench.step()
    status = bench.wait_status(ERROR, 'a second source publishes on it', seen)
    assert 'publishers: /bridge, /plant' in status.message
    for c in bench.commands:
        if c.kind == 'law':
            k = round(c.stamp / DT_NS)
            np.testing.assert_allclose(c.force, bench.run.force[k], rtol=1e-12, atol=1e-12)
    seen = len(bench.statuses)
    for _ in range(3):                     # it left: OK again
        bench.step()
    bench.wait_status(OK, 'tracking', seen)
    fault_matrix.add('stream', f'a second publisher on {topic} (a spoofer at (5, 5, 5), '
                     'interleaved)', since(bench, sent), 'its messages refused: ERROR "a second '
                     'source publishes on it ... publishers: ..."; the vehicle flies on its own '
                     'source, forces unchanged')
