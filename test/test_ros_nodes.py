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

"""The nodes as a ROS user meets them: real processes, live parameters, namespaces, Ctrl-C."""

import math
import os
import re
import signal
import time

from conftest import CONFIG, wait_until
from dftc_ros.config import load_params, with_overrides
from dftc_ros.core.laws import law_from
from dftc_ros.core.timing import dt_nanoseconds, sample_index
from dftc_ros.core.trajectory import trajectory_from
from dftc_ros.ros import conversions as cv
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

pytestmark = pytest.mark.ros

PAPER = os.path.join(CONFIG, 'paper_dt0p01.yaml')
ENU = os.path.join(CONFIG, 'enu_helix.yaml')


def start_loop(launch, params_file, *trajectory, ns=None, plant=(), controller=()):
    """Start the three nodes; ``trajectory`` and ``plant`` hold extra args for those."""
    args = ['--params-file', params_file]
    if ns:
        args += ['-r', f'__ns:=/{ns}', '-r', f'/clock:=/{ns}/clock']
    own = {'lgvi_plant': ['-p', 't_final:=0.0', *plant],
           'trajectory_publisher': list(trajectory),
           'fts_controller': list(controller)}
    return {name: launch(name, *args, *own[name], log_name=f'{ns or ""}{name}')
            for name in ('fts_controller', 'trajectory_publisher', 'lgvi_plant')}


def by_stamp(messages):
    return {cv.from_time(m.header.stamp): m for m in list(messages)}


def call(request, timeout=15.0, attempts=3):
    """
    ``request()`` (a parameter client call) until it is answered; return the answer.

    A service can be matched on its request side before its response reaches this client
    (DDS discovers the two topics apart), so a first request can go unanswered: ask again,
    as a client in a real system would. The requests here are idempotent.
    """
    for attempt in range(attempts):
        future = request()
        deadline = time.monotonic() + timeout / attempts
        while time.monotonic() < deadline and not future.done():
            time.sleep(0.02)
        if future.done():
            return future.result()
    pytest.fail(f'no parameter service answer to {attempts} requests in {timeout} s')


def expected_force(settings, odom, dt):
    law = law_from(settings)
    traj = trajectory_from(load_params(PAPER)['trajectory_publisher'])
    k = sample_index(cv.from_time(odom.header.stamp), dt_nanoseconds(dt))
    state = cv.odometry_to_state(odom)
    return law.force(state.position, state.velocity, traj.preview(k, dt, 3)).force


def test_gain_change_mid_run_shapes_the_next_force(launch, probe):
    # realtime at 100 Hz with a steady push, so the errors (and beta's effect) persist
    start_loop(launch, PAPER, plant=['-p', 'mode:=realtime',
                                     '-p', 'disturbance_force:=[3.0, -2.0, 1.0]'])
    odom_sub, odoms = probe.collect(Odometry, '/odom')
    force_sub, forces = probe.collect(WrenchStamped, '/force_setpoint')
    probe.matched(odom_sub, force_sub)
    wait_until(lambda: len(forces) > 20 and len(odoms) > 20, 30, 'the closed loop to run')
    client = AsyncParameterClient(probe.node, 'fts_controller')
    assert client.wait_for_services(10.0)
    result = call(lambda: client.set_parameters([Parameter('beta', value=0.05)]))
    assert result.results[0].successful, result.results[0].reason
    k_set = max(by_stamp(forces))
    wait_until(lambda: max(by_stamp(forces)) > k_set + 30 * 10_000_000, 30, 'more forces')
    settings = load_params(PAPER)['fts_controller']
    new = settings.changed({'beta': 0.05})
    odom_by, force_by = by_stamp(odoms), by_stamp(forces)
    later = sorted(s for s in force_by if s > k_set + 10 * 10_000_000 and s in odom_by)
    assert later, (k_set, sorted(force_by)[-5:], sorted(odom_by)[-5:])
    for stamp in later[:10]:
        got = cv.wrench_to_force(force_by[stamp])
        odom = odom_by[stamp]
        assert got == pytest.approx(expected_force(new, odom, 0.01), rel=1e-12, abs=1e-12)
        assert got != pytest.approx(expected_force(settings, odom, 0.01), rel=1e-6)


def test_parameter_service_refuses_with_reasons_and_takes_integers_as_doubles(
        launch, probe, tmp_path):
    # every refusal rule is tested without processes (test_parameters.py); here, that the
    # node answers ``ros2 param set`` with them, and that declared types hold: an integer in
    # the YAML or from ``ros2 param set`` is taken as the double parameter it is given for
    shared = ('/**:\n  ros__parameters:\n    robot_name: x500\n'
              '    qos_overrides:\n      /odom:\n        subscription:\n          depth: 5\n')
    params = tmp_path / 'params.yaml'
    params.write_text(shared + open(PAPER).read().replace('    beta: 0.01', '    beta: 1')
                      .replace('    P: [4.0]', '    P: [4]'))
    launch('fts_controller', '--params-file', str(params))
    client = AsyncParameterClient(probe.node, 'fts_controller')
    assert client.wait_for_services(15.0)
    beta, P = call(lambda: client.get_parameters(['beta', 'P'])).values
    assert (beta.type, beta.double_value) == (Parameter.Type.DOUBLE.value, 1.0)
    assert (P.type, list(P.double_array_value)) == (Parameter.Type.DOUBLE_ARRAY.value, [4.0])
    for name, value, reason in [('p', 2.5, r"\bp'? (=|out of range)"),
                                ('P', [-4.0], 'positive definite'),
                                ('mass', 5.0, 'read-only'),
                                ('scheme', 'pid', "'scheme'")]:
        result = call(lambda: client.set_parameters([Parameter(name, value=value)])).results[0]
        assert not result.successful, name
        assert re.search(reason, result.reason), result.reason
    result = call(lambda: client.set_parameters([Parameter('beta', value=2)])).results[0]
    assert result.successful, result.reason
    current = call(lambda: client.get_parameters(['beta', 'p', 'mass'])).values
    assert [(v.type, v.double_value) for v in current] == [
        (Parameter.Type.DOUBLE.value, x) for x in (2.0, 1.2, 4.0)]


def aggregate(statuses, groups: dict) -> dict:
    """
    Group statuses as diagnostic_aggregator's GenericAnalyzer does: ``startswith`` a prefix.

    {group: {name with the prefix removed (``remove_prefix``): [statuses]}}; a status no
    group takes goes to 'Other', as the aggregator's.
    """
    out = {group: {} for group in (*groups, 'Other')}
    for status in statuses:
        group = next((g for g, prefix in groups.items() if status.name.startswith(prefix)),
                     'Other')
        name = status.name.removeprefix(groups.get(group, ''))
        out[group].setdefault(name, []).append(status)
    return out


def test_namespaced_vehicles_fly_their_own_trajectories(launch, probe):
    start_loop(launch, ENU, ns='uav1')
    start_loop(launch, ENU, '-p', 'type:=hover', '-p', 'centre:=[0.0, 0.0, 2.0]', ns='uav2')
    sub1, odom1 = probe.collect(Odometry, '/uav1/odom')
    sub2, odom2 = probe.collect(Odometry, '/uav2/odom')
    _, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
    probe.matched(sub1, sub2)
    wait_until(lambda: len(odom1) > 400 and len(odom2) > 400, 60, 'both vehicles to fly 4 s')
    # issue 19: what the nodes publish groups by name prefix, one stable item per node
    statuses = [s for array in list(diagnostics) for s in array.status]
    groups = aggregate(statuses, {'uav1': '/uav1/', 'uav2': '/uav2/'})
    assert not groups['Other'], [s.name for s in groups['Other']]
    for ns in ('uav1', 'uav2'):
        items = groups[ns]
        nodes = sorted(name.split(':')[0] for name in items)
        assert nodes == ['fts_controller', 'lgvi_plant'], list(items)
        assert all(s.hardware_id == f'/{ns}' for group in items.values() for s in group)
        law = next(group for name, group in items.items() if name.startswith('fts_controller'))
        codes = {}                                         # one message per condition
        for status in law:
            code = {kv.key: kv.value for kv in status.values}['code']
            codes.setdefault(code, set()).add(status.message)
        assert 'tracking' in codes and all(len(m) == 1 for m in codes.values()), codes
        assert not [kv.value for group in items.values() for s in group for kv in s.values
                    if kv.value[:1] in '\'"']                # values carry no quotes
    dt_ns = dt_nanoseconds(0.01)
    helix = trajectory_from(load_params(ENU)['trajectory_publisher'])
    last1 = max(list(odom1), key=lambda m: cv.from_time(m.header.stamp))
    k1 = sample_index(cv.from_time(last1.header.stamp), dt_ns)
    b1 = cv.odometry_to_state(last1).position
    assert b1 == pytest.approx(helix.sample(k1 * 0.01).position, abs=1e-6)
    b2 = cv.odometry_to_state(list(odom2)[-1]).position
    assert b2 == pytest.approx((0.0, 0.0, 2.0), abs=1e-6)


@pytest.mark.parametrize('name', ['fts_controller', 'trajectory_publisher', 'lgvi_plant',
                                  'rotorpy_plant'])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_node_stops_cleanly_on_signal(launch, probe, name, sig):
    process = launch(name, '--params-file', PAPER)
    wait_until(lambda: name in probe.node.get_node_names(), 15, f'{name} to be discovered')
    os.killpg(process.proc.pid, sig)
    assert process.proc.wait(10) == 0
    assert 'Traceback' not in process.log_path.read_text()


@pytest.mark.parametrize('old, new, named', [
    ('    beta: 0.01', '    betta: 0.02', "unknown parameter 'betta'; did you mean 'beta'?"),
    ('    p: 1.2', '    p: 3.0', "'p' = 3 is outside (1, 2)"),
    ('    P: [4.0]', '    P: [1.0, 2.0]', "'P'"),
    ('    scheme: discrete', '    scheme: pid', "'scheme'"),
    ('    beta: 0.01', '    beta: fast', "'beta' must be a number"),
    (None, None, "parameters file 'missing.yaml' cannot be read"),
    ('    beta: 0.01', '    beta: [1', 'is not valid YAML'),
    ('    gravity: [0.0, 0.0, 9.81]', '    gravity: [0, 0, 9.81]', 'mixes types'),
])
def test_bad_yaml_exits_at_start_up_in_one_line_naming_the_key(launch, tmp_path, old, new,
                                                               named):
    # start-up needs no DDS, but the exit code and the output are a process's
    bad = tmp_path / 'bad.yaml'
    if old is None:
        bad = 'missing.yaml'
    else:
        text = open(PAPER).read()
        assert old in text
        bad.write_text(text.replace(old, new))
    process = launch('fts_controller', '--params-file', str(bad))
    assert process.proc.wait(20) == 2
    lines = process.log_path.read_text().strip().splitlines()
    assert len(lines) == 1 and named in lines[0], lines


def test_unknown_key_given_with_dash_p_exits_naming_the_closest(launch):
    process = launch('fts_controller', '--params-file', PAPER, '-p', 'kapa:=0.1')
    assert process.proc.wait(20) == 2
    assert process.log_path.read_text().strip() == (
        "fts_controller: unknown parameter 'kapa'; did you mean 'kappa'?")


def test_override_params_reach_the_core(tmp_path):
    params = with_overrides(load_params(PAPER), {'beta': 0.5})
    assert params['fts_controller'].beta == 0.5


def test_five_vehicles_one_controller_killed_the_others_fly_on(launch, probe, fault_matrix):
    # lockstep, each vehicle on its own clock: "unaffected" can then be checked exactly
    vehicles = [f'uav{i}' for i in range(1, 6)]
    # (force_timeout 8 s: fifteen processes starting on two cores can take seconds to match a
    # trajectory publisher, and the controller publishes no setpoint before the law's first)
    nodes = {ns: start_loop(launch, ENU, ns=ns, plant=['-p', 'force_timeout:=8.0'])
             for ns in vehicles}
    subs = {ns: probe.collect(Odometry, f'/{ns}/odom') for ns in vehicles}
    probe.matched(*(sub for sub, _ in subs.values()))

    def steps(ns):
        box = subs[ns][1]
        return max((cv.from_time(m.header.stamp) for m in list(box)), default=0) // 10_000_000

    wait_until(lambda: all(steps(ns) > 50 for ns in vehicles), 120, 'all five loops to run')
    victim = nodes['uav3']['fts_controller']
    os.killpg(victim.proc.pid, signal.SIGKILL)
    killed = time.monotonic()
    before = {ns: steps(ns) for ns in vehicles}
    plant = nodes['uav3']['lgvi_plant']
    assert plant.proc.wait(60) == 1  # its plant notices and stops, it does not hang
    detected = time.monotonic() - killed
    assert 'no force_setpoint' in plant.log_path.read_text()
    others = [ns for ns in vehicles if ns != 'uav3']
    wait_until(lambda: all(steps(ns) > max(before[ns], 400) + 100 for ns in others), 180,
               'the other four to fly on')
    helix = trajectory_from(load_params(ENU)['trajectory_publisher'])
    for ns in others:  # exactly as a vehicle alone would: converged to the helix
        last = max(list(subs[ns][1]), key=lambda m: cv.from_time(m.header.stamp))
        k = sample_index(cv.from_time(last.header.stamp), dt_nanoseconds(0.01))
        assert cv.odometry_to_state(last).position == pytest.approx(
            helix.sample(k * 0.01).position, abs=1e-9), ns
    fault_matrix.add('process', 'kill -9 one controller of five namespaced lockstep vehicles',
                     detected, "that vehicle's plant stops after force_timeout (8 s) with an "
                     'error; the other four fly on and converge to 1e-9 m, unaffected')


@pytest.mark.parametrize('gap', [1, 10])
def test_reference_windows_stay_ahead_of_a_decimated_clock(launch, probe, gap):
    # /clock every `gap` steps (the plant's clock_decimation): before the next tick the
    # controller answers up to k + gap - 1 and needs the preview to k + gap + 1. With 20-point
    # windows and a gap of 10, "re-publish when half is used" alone would fall short by 2.
    from dftc_ros.ros import qos
    from rosgraph_msgs.msg import Clock
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    launch('trajectory_publisher', '--params-file', PAPER, '-p', 'preview_points:=20')
    sub, windows = probe.collect(MultiDOFJointTrajectory, 'reference')
    clock_pub = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
    wait_until(lambda: clock_pub.get_subscription_count() > 0, 20, 'the publisher to match')
    probe.matched(sub)
    dt_ns = dt_nanoseconds(0.01)
    covered = set()
    for k in range(0, 200, gap):
        clock_pub.publish(cv.clock(k * dt_ns))
        needed = set(range(k, k + gap + 2))
        sent = [time.monotonic()]

        def ahead():
            for msg in list(windows):
                covered.update(cv.trajectory_to_preview(msg, dt_ns))
            if k == 0 and time.monotonic() - sent[0] > 0.5:  # the very first tick can be
                clock_pub.publish(cv.clock(0))              # lost to discovery: tick again
                sent[0] = time.monotonic()
            return needed <= covered
        wait_until(ahead, 10.0, f'the reference to cover t_{k} ... t_{k + gap + 1}')
    # a window per 10 steps (half of 20 used), at most one per tick
    assert len(windows) <= 200 // max(gap, 10) + 1


def test_tilt_limit_caps_every_force_the_controller_publishes(launch, probe):
    start_loop(launch, PAPER, controller=['-p', 'max_tilt:=5.0'])
    odom_sub, odoms = probe.collect(Odometry, '/odom')
    force_sub, forces = probe.collect(WrenchStamped, '/force_setpoint')
    probe.matched(odom_sub, force_sub)
    wait_until(lambda: len(by_stamp(forces)) > 40, 30, 'the closed loop to run')
    settings = load_params(PAPER)['fts_controller'].changed({'max_tilt': 5.0})
    odom_by, force_by = by_stamp(odoms), by_stamp(forces)
    tilts = []
    for stamp in sorted(s for s in force_by if s in odom_by)[:40]:
        got = cv.wrench_to_force(force_by[stamp])
        assert got == pytest.approx(expected_force(settings, odom_by[stamp], 0.01),
                                    rel=1e-12, abs=1e-12)
        up = -got[2]  # paper gravity +9.81 e3: "up" is -e3
        tilts.append(math.degrees(math.atan2(math.hypot(got[0], got[1]), up)))
    assert max(tilts) <= 5.0 + 1e-9
    assert max(tilts) == pytest.approx(5.0)  # the 1 m start error needs more: clipped
