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


def truncated_odometry(bench):
    """odom_k's bytes cut short: not a message of its type at all (the stamp survives)."""
    from rclpy.serialization import serialize_message
    k = bench.k
    bench.ref_pub.publish(bench.reference(k))
    bench.odom_pub.publish(serialize_message(bench.odometry(k))[:40])
    bench.k += 1
    return k * DT_NS


def nan_odometry(bench):
    k = bench.k
    msg = bench.odometry(k)
    msg.pose.pose.position.y = math.nan
    bench.ref_pub.publish(bench.reference(k))
    bench.odom_pub.publish(msg)
    bench.k += 1
    return k * DT_NS


def truncated_reference(bench):
    from rclpy.serialization import serialize_message
    bench.ref_pub.publish(serialize_message(bench.reference(bench.k))[:60])


# Every input fault of the matrix runs in-process on the node's own path
# (test_core_fault_matrix.py); these go through DDS and the node's callbacks as a check that
# the process takes the same path (raw CDR bytes, the rejection on /diagnostics).
INPUT_FAULTS = [
    ('odometry position NaN', nan_odometry, 'odometry position is not finite'),
    ('odometry bytes cut short (40 of ~700)', truncated_odometry,
     '40 bytes that are not a nav_msgs/msg/Odometry'),
    ('reference bytes cut short (60)', truncated_reference,
     '60 bytes that are not a trajectory_msgs/msg/MultiDOFJointTrajectory'),
]


@pytest.mark.parametrize('fault, inject, reason', INPUT_FAULTS, ids=[f[0] for f in INPUT_FAULTS])
def test_bad_input_through_dds_never_reaches_the_actuator(bench, fault, inject, reason):
    bench.step()
    seen = len(bench.statuses())
    before = {cv.from_time(f.header.stamp) for f in list(bench.forces)}
    stamp = inject(bench)
    bench.wait_status(DiagnosticStatus.ERROR, reason, seen)
    seen = len(bench.statuses())
    for _ in range(2):
        bench.step()                                 # valid input is answered again ...
    bench.wait_status(DiagnosticStatus.OK, 'tracking', seen)  # ... and reported OK
    if stamp is not None:
        assert len(bench.forces_at(stamp)) == (1 if stamp in before else 0), fault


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


def test_stale_odometry_enters_the_failsafe_and_recovers(bench, fault_matrix):
    bench.step()
    seen = len(bench.statuses())
    count = len(bench.forces)
    stopped = time.monotonic()
    status = bench.wait_status(DiagnosticStatus.ERROR, 'stale odometry', seen, timeout=5.0)
    detected = time.monotonic() - stopped
    age = float({v.key: v.value for v in status.values}['odometry_age_s'])
    wait_until(lambda: len(bench.forces) > count + 3, 5.0, 'failsafe forces')
    failsafe = [cv.wrench_to_force(f) for f in list(bench.forces)[count:]]
    hover = (0.0, 0.0, -4.0 * 9.81)  # hold = -m g, paper gravity +9.81 e3
    assert all(f == pytest.approx(hover) for f in failsafe)
    assert age >= 0.5  # not before odom_timeout
    seen = len(bench.statuses())
    bench.step()
    bench.wait_status(DiagnosticStatus.OK, 'recovered', seen)
    fault_matrix.add('timing', 'odometry stops (stale, odom_timeout 0.5 s)', detected,
                     'ERROR "stale odometry"; failsafe hold = -m g every Δt; recovered on the '
                     'next valid sample')


# -- streams and time (issue 10, A): the controller never falls silent ------------------------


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
