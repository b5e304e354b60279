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
The nodes from their defaults: waiting for a controller, finishing, resetting, Ctrl-C, files.

Real node processes over the session's DDS domain (issue 10 B), except the parameters-file
checks at the end, which need no rclpy.init.
"""

from datetime import timedelta
import os
import re
import signal
import subprocess
import sys
import threading
import time
import warnings

from conftest import CONFIG, stacks, wait_until
from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.settings import TrajectorySettings
from dftc_ros.core.timing import dt_nanoseconds
from dftc_ros.core.trajectory import trajectory_from
from dftc_ros.ros import conversions as cv
from dftc_ros.ros import qos
from dftc_ros.ros.parameters import startup_values
from dftc_ros.ros.runner import STOP_LIMIT
from dftc_ros.sim.orchestrate import node_command, remove_stale_shared_memory
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

pytestmark = pytest.mark.ros

PAPER = os.path.join(CONFIG, 'paper_dt0p01.yaml')
BACKSTOP = f'Timeout ({timedelta(seconds=STOP_LIMIT)})!'  # faulthandler's, runner.bound_the_stop
NODES = ('fts_controller', 'trajectory_publisher', 'lgvi_plant')
SIGNALLED = NODES + ('rotorpy_plant',)  # every executable that builds a node
DT_NS = dt_nanoseconds(0.01)


def stamps(messages):
    return [cv.from_time(m.header.stamp) for m in list(messages)]


def plant_status(diagnostics):
    """Messages of the plant's DiagnosticStatus, in order."""
    return [s.message for array in list(diagnostics) for s in array.status
            if s.name.endswith('lgvi_plant: LGVI plant')]


def finished_at(diagnostics):
    """Return the times (value ``t``, s) at which the plant said it finished."""
    return {float({v.key: v.value for v in s.values}['t']) for array in list(diagnostics)
            for s in array.status if s.name.endswith('lgvi_plant: LGVI plant')
            and s.message.startswith('finished: holding the last state')}


def trigger(probe, service, timeout=15.0):
    """Call a std_srvs/Trigger service; return its response."""
    client = probe.node.create_client(Trigger, service)
    assert client.wait_for_service(timeout), f'{service} not offered'
    future = client.call_async(Trigger.Request())
    wait_until(future.done, timeout, f'an answer from {service}')
    return future.result()


def tracking_errors(odoms, settings=TrajectorySettings()):
    """(t, ‖b - b_d(t)‖) of each odometry message, sorted by t (default helix)."""
    helix = trajectory_from(settings)
    by_stamp = {cv.from_time(m.header.stamp): cv.odometry_to_state(m).position
                for m in list(odoms)}
    return [(ns * 1e-9, float(np.linalg.norm(by_stamp[ns] - helix.sample(ns * 1e-9).position)))
            for ns in sorted(by_stamp)]


# -- item 7: the three nodes with no parameters at all fly ------------------------------------
def test_three_nodes_started_with_no_parameters_fly(launch, probe):
    # no --params-file, no -p: lockstep plant on its own /clock, controller and trajectory
    # publisher on rclpy's default use_sim_time false (the trajectory follows the /clock)
    odom_sub, odoms = probe.collect(Odometry, 'odom')
    force_sub, forces = probe.collect(WrenchStamped, 'force_setpoint')
    diag_sub, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
    # the plant first, heard before a controller can answer its t = 0 (it re-sends it)
    launch('lgvi_plant')
    probe.matched(odom_sub)
    for name in NODES[:2]:
        launch(name)
    probe.matched(force_sub)
    last = 500 * DT_NS  # t_final 5 s
    wait_until(lambda: last in stamps(odoms), 60, 'the default run to reach t_final = 5 s')
    # the lockstep plant steps only on the force stamped t_k: its odometry of every step
    # 0 ... 500 (heard from the start) shows a force for every step (the probe's own force
    # subscription may match the controller after the loop has run seconds ahead)
    assert set(stamps(odoms)) >= {k * DT_NS for k in range(501)}
    assert forces and all(s in set(stamps(odoms)) for s in stamps(forces))
    errors = tracking_errors(odoms)
    assert errors[0][0] == 0.0 and errors[0][1] > 0.5  # starts 1.17 m off the helix
    assert errors[-1][0] == 5.0 and errors[-1][1] < 1e-6  # and ends on it
    wait_until(lambda: 5.0 in finished_at(diagnostics), 5, 'the plant to say finished')


# -- item 8: a realtime plant does not fall before its controller answers ---------------------
def test_realtime_plant_holds_the_initial_state_until_a_controller_answers(launch, probe,
                                                                           fault_matrix):
    odom_sub, odoms = probe.collect(Odometry, 'odom')
    diag_sub, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
    plant = launch('lgvi_plant', '-p', 'mode:=realtime', '-p', 't_final:=0.0')
    probe.matched(odom_sub)
    wait_until(lambda: len(odoms) > 100, 20, 'the waiting plant to publish at 1/dt')
    time.sleep(1.0)  # no controller for a further second
    assert set(stamps(odoms)) == {0}
    assert {tuple(cv.odometry_to_state(m).position) for m in list(odoms)} == {(1.0, 0.0, 0.0)}
    wait_until(lambda: any(m.startswith('waiting for a controller')
                           for m in plant_status(diagnostics)), 5, 'the waiting status')
    assert 'waiting' in plant.log_path.read_text()
    launch('fts_controller')
    launch('trajectory_publisher')
    wait_until(lambda: max(stamps(odoms)) >= 100 * DT_NS, 30, 'the loop to run 1 s')
    errors = tracking_errors(odoms)
    z = [cv.odometry_to_state(m).position[2] for m in list(odoms)]
    assert min(z) > -0.05, min(z)  # it did not fall (old plant: -4.9 m after 1 s)
    assert errors[-1][1] < errors[0][1]
    assert any(m == 'running' for m in plant_status(diagnostics))
    fault_matrix.add('timing', 'realtime plant started 1.5 s before its controller', None,
                     'publishes the initial state at t = 0 without stepping until a force '
                     'stamped t = 0 answers (wait_for_controller); no free fall')


# -- item 10: finished, then reset and flown again without restarting a process ---------------
def test_finished_plant_says_so_and_reset_flies_the_same_run_again(launch, probe,
                                                                   fault_matrix):
    odom_sub, odoms = probe.collect(Odometry, 'odom')
    diag_sub, diagnostics = probe.collect(DiagnosticArray, '/diagnostics')
    # the plant first, heard before a controller can start the run (a loaded machine can
    # fly all 50 steps before the probe's subscription matches: it missed t_final)
    plant = launch('lgvi_plant', '-p', 't_final:=0.5')
    probe.matched(odom_sub)
    for name in NODES[:2]:
        launch(name)
    end = 50 * DT_NS
    wait_until(lambda: end in stamps(odoms), 60, 'the first run to reach t_final = 0.5 s')
    first = [m for m in list(odoms) if cv.from_time(m.header.stamp) == end][-1]
    wait_until(lambda: 0.5 in finished_at(diagnostics), 5, 'the plant to say finished')
    ended, at_end = time.monotonic(), len(diagnostics)
    # the end of the run is a state (issue 19): the plant leaves odom, the controller reads
    # WARN idle, not ERROR stale odometry once a second
    wait_until(lambda: probe.node.count_publishers('/odom') == 0, 5, 'the plant to leave odom')
    idle = wait_until(lambda: [s for a in list(diagnostics) for s in a.status
                               if s.name.endswith('FTS law') and 'idle' in s.message], 10,
                      'the controller to say idle')[0]
    assert idle.level == DiagnosticStatus.WARN and 'the odometry source left' in idle.message
    fault_matrix.add('stream', 'the end of a run: lgvi_plant reaches t_final (the controller '
                     'left running)', time.monotonic() - ended, 'the plant leaves odom; the '
                     'controller: WARN "idle since t = ... s: the odometry source left", '
                     'logged once, never ERROR; ~/reset flies the same run again')
    assert not [s for a in list(diagnostics)[at_end:] for s in a.status   # after the end
                if s.name.endswith('FTS law') and s.level == DiagnosticStatus.ERROR]
    answer = trigger(probe, '/lgvi_plant/start')
    assert not answer.success and '~/reset' in answer.message, answer.message
    # finished is a quiet state: a force after the end, even one off the Δt grid, is no news
    force_pub = probe.node.create_publisher(WrenchStamped, '/force_setpoint', qos.CONTROL)
    wait_until(lambda: force_pub.get_subscription_count() > 0, 10, 'the plant to match')
    for _ in range(10):  # over a second: no answer comes to wait for, nothing happens
        for ns in (end, end + DT_NS // 2):
            force_pub.publish(cv.force_to_wrench((0.0, 0.0, -39.24), ns, 'odom'))
        time.sleep(0.1)
    assert 'ignored force setpoint' not in plant.log_path.read_text()
    count = len(odoms)
    answer = trigger(probe, '/lgvi_plant/reset')
    assert answer.success, answer.message
    wait_until(lambda: any(cv.from_time(m.header.stamp) == 0 for m in list(odoms)[count:]), 5,
               'the initial state again at t = 0')
    wait_until(lambda: end in stamps(list(odoms)[count:]), 30,
               'the restarted run to reach t_final again (the controller resynchronises)')
    second = [m for m in list(odoms)[count:] if cv.from_time(m.header.stamp) == end][-1]
    # lockstep is deterministic: the same run, to the last bit
    assert cv.odometry_to_state(second).position.tolist() == \
        cv.odometry_to_state(first).position.tolist()
    wait_until(lambda: plant_status(diagnostics)[-1].startswith('finished'), 5,
               'the plant to say finished again')


def test_reset_with_autostart_false_waits_for_start_again(launch, probe):
    odom_sub, odoms = probe.collect(Odometry, 'odom')
    launch('lgvi_plant', '-p', 'autostart:=false', '-p', 'mode:=realtime',
           '-p', 't_final:=0.0', '-p', 'wait_for_controller:=false')
    probe.matched(odom_sub)
    wait_until(lambda: len(odoms) > 5, 20, 'the heartbeat of sample 0')
    assert trigger(probe, '/lgvi_plant/start').success
    wait_until(lambda: max(stamps(odoms)) > 20 * DT_NS, 20, 'the started plant to step')
    answer = trigger(probe, '/lgvi_plant/reset')
    assert answer.success and 'waiting for ~/start' in answer.message, answer.message
    time.sleep(0.3)  # messages already on the way
    count = len(odoms)
    time.sleep(1.0)
    assert set(stamps(list(odoms)[count:])) == {0}
    answer = trigger(probe, '/lgvi_plant/start')
    assert answer.success, answer.message
    wait_until(lambda: max(stamps(list(odoms)[count:])) > 20 * DT_NS, 20, 'stepping again')


def test_trajectory_publisher_republishes_when_the_clock_goes_back(launch, probe):
    launch('trajectory_publisher', '-p', 'use_sim_time:=true')
    sub, windows = probe.collect(MultiDOFJointTrajectory, 'reference')
    clock_pub = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
    wait_until(lambda: clock_pub.get_subscription_count() > 0, 20, 'the /clock subscriber')
    probe.matched(sub)

    def from_zero():
        return sum(cv.from_time(m.header.stamp) == 0 for m in list(windows))

    def tick_zero_until_heard():
        clock_pub.publish(cv.clock(0))  # a first tick can be lost to discovery: repeat it
        return from_zero()
    wait_until(tick_zero_until_heard, 10, 'a window from t = 0', poll=0.3)
    for k in (10, 20):
        clock_pub.publish(cv.clock(k * DT_NS))
    time.sleep(0.5)
    before = from_zero()
    assert len(windows) == before  # 10 and 20 lie in the first window: nothing new
    clock_pub.publish(cv.clock(0))  # a plant's ~/reset
    wait_until(lambda: from_zero() > before, 5, 'the window from t = 0 again')


@pytest.mark.parametrize('max_acceleration', [3.0, 0.0])
def test_a_setpoint_moved_while_running_is_blended_in_not_jumped_to(
        launch, probe, max_acceleration):
    # issue 18, part 3: `ros2 param set /trajectory_publisher centre "[1.0, 0.0, 0.5]"` on a
    # hover; the reference moves along the minimum-jerk blend (max_acceleration 0: a jump)
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    launch('trajectory_publisher', '-p', 'use_sim_time:=true', '-p', 'type:=hover',
           '-p', f'max_acceleration:={max_acceleration}')
    sub, windows = probe.collect(MultiDOFJointTrajectory, 'reference')
    clock_pub = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
    wait_until(lambda: clock_pub.get_subscription_count() > 0, 20, 'the /clock subscriber')
    probe.matched(sub)

    def tick_until_heard(k):
        clock_pub.publish(cv.clock(k * DT_NS))   # a first tick can be lost to discovery
        return [m for m in list(windows) if cv.from_time(m.header.stamp) == k * DT_NS]
    wait_until(lambda: tick_until_heard(0), 10, 'a window from t = 0', poll=0.3)
    clock_pub.publish(cv.clock(100 * DT_NS))     # t = 1 s
    wait_until(lambda: tick_until_heard(100), 10, 'the window from t = 1 s', poll=0.3)
    client = AsyncParameterClient(probe.node, 'trajectory_publisher')
    assert client.wait_for_services(10.0)
    count = len(windows)
    future = client.set_parameters([Parameter('centre', value=[1.0, 0.0, 0.5])])
    wait_until(future.done, 10, 'the parameter set')
    assert future.result().results[0].successful
    wait_until(lambda: len(windows) > count, 10, 'the window of the new setpoint')
    points = {}
    for k in range(100, 400, 25):                # the windows over the next 3 s
        clock_pub.publish(cv.clock(k * DT_NS))
        wait_until(lambda: any(cv.from_time(m.header.stamp) <= k * DT_NS
                               < cv.from_time(m.header.stamp) + 50 * DT_NS
                               for m in list(windows)[count:]), 10, f'a window over t_{k}')
    for message in list(windows)[count:]:
        points.update(cv.trajectory_to_points(message))
    times = sorted(points)
    positions = np.array([points[t].position for t in times])
    accelerations = np.array([np.linalg.norm(points[t].acceleration) for t in times])
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
    assert positions[-1].tolist() == [1.0, 0.0, 0.5]
    if max_acceleration:
        assert positions[0].tolist() == [0.0, 0.0, 0.0]   # from where the reference was
        assert steps.max() < 0.02 and accelerations.max() <= 3.0
    else:                                                 # the jump of old: at once
        assert positions[0].tolist() == [1.0, 0.0, 0.5]


def test_trajectory_publisher_on_wall_time_follows_a_clock_once_one_is_published(launch,
                                                                                 probe):
    process = launch('trajectory_publisher')  # use_sim_time false: wall time from start-up
    sub, windows = probe.collect(MultiDOFJointTrajectory, 'reference')
    clock_pub = probe.node.create_publisher(Clock, '/clock', qos.CLOCK)
    wait_until(lambda: clock_pub.get_subscription_count() > 0, 20, 'the /clock subscriber')
    probe.matched(sub)
    k = 100_000  # 1000 s: far beyond what wall time since start-up gives

    def window_at_k():
        clock_pub.publish(cv.clock(k * DT_NS))
        return any(cv.from_time(m.header.stamp) == k * DT_NS for m in list(windows))
    wait_until(window_at_k, 10, 'a window from the /clock time', poll=0.3)
    assert '/clock heard' in process.log_path.read_text()


# -- item 7: a node alone says what is missing ----------------------------------------------
def test_lockstep_plant_alone_says_no_controller_is_there(launch, fault_matrix):
    plant = launch('lgvi_plant', '-p', 'force_timeout:=1.0')
    started = time.monotonic()
    assert plant.proc.wait(30) == 1
    log = plant.log_path.read_text()
    assert 'no node publishes force_setpoint' in log, log
    fault_matrix.add('process', 'lockstep plant started without a controller',
                     time.monotonic() - started, 'stops with exit 1 after force_timeout, '
                     'saying that no node publishes force_setpoint')


# -- item 9: one SIGINT or SIGTERM ends every node within 2 s, at any moment ------------------
def _stop_once(name, args, delay, sig, log_path):
    """Start ``name``, send ``sig`` after ``delay`` s; return (exit code, seconds, output)."""
    with open(log_path, 'wb') as log:
        proc = subprocess.Popen(node_command(name) + ['--ros-args', *args], stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=dict(os.environ, PYTHONUNBUFFERED='1'),
                                start_new_session=True)
        time.sleep(delay)
        sent = time.monotonic()
        os.killpg(proc.pid, sig)
        try:
            code = proc.wait(2.0)
        except subprocess.TimeoutExpired:
            code = None
        took = time.monotonic() - sent
        where = ''
        if code is None:
            where = '\nits threads 2 s after the signal:\n' + stacks(proc.pid)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return code, took, log_path.read_text(errors='replace') + where


def _imports(lines):
    """Return the modules of ``python -X importtime``'s lines, in the order their imports ended."""
    return [line.rsplit('|', 1)[1].strip() for line in lines
            if line.startswith('import time:') and '|' in line]


@pytest.mark.parametrize('name', SIGNALLED)
def test_a_node_s_executable_imports_nothing_before_its_sigint_guard(name):
    # setuptools' own wrapper read importlib.metadata (~50 ms of imports) before the first
    # line of the package: a SIGINT there was swallowed in an import lock's callback and
    # lgvi_plant ran on (issue 16). setup.py writes scripts that import the node at once.
    script, = node_command(name)
    text = open(script).read()
    assert 'importlib' not in text and f'from dftc_ros.nodes.{name} import main' in text, text
    python = text.splitlines()[0][2:].strip()
    start_up = subprocess.run([python, '-X', 'importtime', '-c', 'pass'], capture_output=True,
                              text=True, timeout=30).stderr.splitlines()
    proc = subprocess.Popen([python, '-X', 'importtime', script, '--ros-args', '-p',
                             't_final:=0.0'], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            stdin=subprocess.DEVNULL, text=True)
    seen = []
    try:
        for line in proc.stderr:     # the guard is set once dftc_ros.nodes' import ends
            seen.append(line)
            if _imports([line]) == ['dftc_ros.nodes']:
                break
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=30)
    assert _imports(seen)[-1:] == ['dftc_ros.nodes'], seen[-5:]
    extra = set(_imports(seen)) - set(_imports(start_up)) - {'dftc_ros', 'dftc_ros.nodes'}
    assert not extra, sorted(extra)


def _before_our_code(traceback: str) -> bool:
    """
    Tell whether it is a KeyboardInterrupt raised in Python's own start-up, before dftc_ros ran.

    A SIGINT in the first ~0.1 s lands in the interpreter (``site``: "Fatal Python error:
    init_import_site", exit 1) or the entry-point script (importlib.metadata); no code of
    this package runs there, so Python's default applies.
    """
    frames = re.findall(r'File "([^"]+)"', traceback)
    return (traceback.rstrip().endswith('KeyboardInterrupt')
            and not any(re.search(r'dftc_ros/(nodes|ros|core)/|rclpy', f) for f in frames))


def test_one_signal_ends_every_node_within_2_s_at_any_moment(tmp_path, fault_matrix):
    delays = np.linspace(0.05, 1.5, 10)
    runs, failures, backstopped, swallowed_runs = [], [], [], []

    def node_runs(name):
        for i, delay in enumerate(delays):
            sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
            code, took, out = _stop_once(name, ['--params-file', PAPER], float(delay), sig,
                                         tmp_path / f'{name}-{i}.log')
            quiet = 'Traceback' not in out and 'Exception ignored' not in out
            python_start = sig == signal.SIGINT and _before_our_code(out)  # rc -2, or 1
            # CPython itself catches a KeyboardInterrupt raised while it checks whether the
            # script is an import path entry ("Failed checking if argv[0] is an import path
            # entry"), or in the weakref callback of an import lock ("Exception ignored in:
            # <function _get_module_lock.<locals>.cb"), prints it and runs on. Neither can be
            # in this package's imports, where SIGINT has its default action from
            # dftc_ros/nodes/__init__.py on (no KeyboardInterrupt is raised there): it is
            # Python's start-up, before the script's first line (each seen once in five
            # fresh-clone runs at 0.05 s, the second in setuptools' wrapper's importlib.metadata,
            # which the scripts no longer import: the test above; dftc_sim and dftc_bringup
            # follow a SIGINT with SIGTERM, then SIGKILL, after their grace periods)
            swallowed = (sig == signal.SIGINT and code is None and out.startswith((
                'Failed checking if argv[0] is an import path entry',
                'Exception ignored in: <function _get_module_lock.<locals>.cb')))
            if swallowed:
                swallowed_runs.append(name)   # it ran on, and was killed at 2 s
                continue
            runs.append((name, took))
            # a stop that hung, ended by runner.bound_the_stop (the test below): one in CI
            # was a hang (before the backstop), none in over 2,000 runs here; a hang of the
            # package's own would end most runs so, and fail the count below
            if code == 1 and BACKSTOP in out:
                backstopped.append((name, sig.name, round(float(delay), 2), out[-3000:]))
                continue
            if code is None or not (quiet and code in (0, -sig)
                                    or python_start and code in (1, -sig)):
                failures.append((name, sig.name, round(float(delay), 2), code,
                                 round(took, 2), out[-600:]))
    threads = [threading.Thread(target=node_runs, args=(name,)) for name in SIGNALLED]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not failures, failures
    assert len(backstopped) <= 1, backstopped
    for run in backstopped:   # passed, but where it hung is worth reading in the CI log
        warnings.warn(f'a stop ended by the backstop: {run}')
    assert len(runs) + len(swallowed_runs) == 10 * len(SIGNALLED)
    fault_matrix.add('process', 'one SIGINT or SIGTERM 0.05-1.5 s after start (imports, '
                     'construction, discovery, spinning), 10 runs per node',
                     max(t for _, t in runs),
                     'every node ends within 2 s: exit 0, or killed by the signal itself '
                     'during the imports; no traceback from the package'
                     + (f'; {len(backstopped)} ended by the stop backstop' if backstopped
                        else '')
                     + (f"; {len(swallowed_runs)} SIGINT swallowed by CPython's own start-up "
                        '(before the package: the node ran on)' if swallowed_runs else ''))


HANGING_NODE = """
import ctypes, os, sys, time
from dftc_ros.ros.runner import run_node
from rclpy.node import Node

HANG_IN = os.environ['HANG_IN']

class Hangs(Node):
    def __init__(self, startup):
        super().__init__('hangs')
        self.timer = self.create_timer(0.05, self.on_timer)
    def on_timer(self):
        self.timer.cancel()
        self.get_logger().info('spinning')
        while HANG_IN == 'callback':      # a callback that never returns
            time.sleep(0.05)
    def destroy_node(self):
        if HANG_IN == 'clean-up':         # in C and holding the GIL, as a hung middleware
            ctypes.PyDLL(None).sleep(30)
        super().destroy_node()

sys.exit(run_node(Hangs, 'hangs'))
"""


@pytest.mark.parametrize('where, frame', [('clean-up', 'in destroy_node'),
                                          ('callback', 'in on_timer')])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_that_hangs_still_ends_the_node(tmp_path, sig, where, frame, fault_matrix):
    # the old runner never ended (or waited out the 30 s); runner.bound_the_stop ends it
    # STOP_LIMIT after the signal, with exit code 1 and the stack of the hang, even with the
    # GIL held there (the clean-up) or with the loop never reached again (the callback)
    log_path = tmp_path / 'hangs.log'
    with open(log_path, 'wb') as log:
        proc = subprocess.Popen([sys.executable, '-c', HANGING_NODE], stdout=log,
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=dict(os.environ, PYTHONUNBUFFERED='1', HANG_IN=where))
        try:
            wait_until(lambda: 'spinning' in log_path.read_text(), 20, 'the node to spin')
            sent = time.monotonic()
            proc.send_signal(sig)
            try:
                code = proc.wait(10.0)
            except subprocess.TimeoutExpired:
                pytest.fail(f'still there 10 s after {sig.name}:\n{stacks(proc.pid)}')
            took = time.monotonic() - sent
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            remove_stale_shared_memory()   # the backstop skips Fast DDS's clean-up
    out = log_path.read_text()
    assert code == 1, out
    assert BACKSTOP in out and frame in out and 'in run_node' in out, out
    hang = ('clean-up hangs in C, holding the GIL (a hung middleware)' if where == 'clean-up'
            else 'callback never returns')
    fault_matrix.add('process', f'{sig.name} to a node whose {hang}', took,
                     f'ended {STOP_LIMIT:g} s after the signal by the stop backstop, exit 1, '
                     "its Python threads' stacks on stderr")


# -- item 11: parameters files --------------------------------------------------------------
def test_a_wildcard_typo_is_accepted_with_a_warning(launch, tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    robot_name: x500\n    betta: 0.02\n'
                      '    qos_overrides:\n      /odom:\n        publisher:\n'
                      '          depth: 5\n')
    plant = launch('lgvi_plant', '--params-file', str(params), '-p', 't_final:=0.0')
    wait_until(lambda: 'lockstep plant' in plant.log_path.read_text(), 20, 'the plant to run')
    log = plant.log_path.read_text()
    assert "no node of dftc_ros has a parameter 'betta'; did you mean 'beta'?" in log
    assert 'robot_name' not in log and 'qos_overrides' not in log
    assert plant.proc.poll() is None


@pytest.mark.parametrize('text, named', [
    ('lgvi_plant: 5\n', "section 'lgvi_plant' has no ros__parameters"),
    ('lgvi_plant:\n  ros__parameters: 5\n', "ros__parameters of 'lgvi_plant' must map names"),
    ('/**:\n  ros__parameters:\n    mass:\n', 'mass has no value'),
    ('uav1:\n  lgvi_plant:\n    ros__parameters:\n      mas: 1.0\n',
     "unknown parameter 'mas'; did you mean 'mass'?"),
])
def test_files_rcl_would_refuse_are_refused_in_one_line(launch, tmp_path, text, named):
    params = tmp_path / 'params.yaml'
    params.write_text(text)
    plant = launch('lgvi_plant', '--params-file', str(params), '-r', '__ns:=/uav1')
    assert plant.proc.wait(20) == 2
    lines = plant.log_path.read_text().strip().splitlines()
    assert len(lines) == 1 and named in lines[0], lines


def test_nested_namespace_sections_are_the_node_s_own(tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('uav1:\n  lgvi_plant:\n    ros__parameters:\n      mass: 2.0\n'
                      '/**:\n  lgvi_plant:\n    ros__parameters:\n      dt: 0.02\n')
    argv = ['exe', '--ros-args', '-r', '__ns:=/uav1', '--params-file', str(params)]
    assert startup_values(argv, 'lgvi_plant').own == {'mass': 2.0, 'dt': 0.02}
    root = ['exe', '--ros-args', '--params-file', str(params)]
    assert startup_values(root, 'lgvi_plant').own == {'dt': 0.02}
    with pytest.raises(InvalidParameterError, match='has no value'):
        params.write_text('/**:\n  ros__parameters:\n    robot_name:\n')
        startup_values(argv, 'lgvi_plant')


# -- a realtime plant starved of CPU flies the newest command, never a backlog ----------------
def test_a_realtime_plant_back_from_a_stall_holds_the_newest_command(launch, probe,
                                                                     fault_matrix):
    # a loaded machine starves the plant: the commands pile up in its queue. Taken one an
    # executor wake, it flew them in order, each a backlog old: beside one busy process a
    # core the README's realtime rotorpy example climbed 0.1-0.8 m off its hover setpoint in
    # 2 s while the controller asked for the least thrust (6 runs of 6). Here the plant is
    # stopped (SIGSTOP) while 400 commands pushing +x come, then one pushing -x: back, it
    # must fly the last one at once
    mass, queued = 4.0, 400
    arrivals = []
    odom_sub = probe.node.create_subscription(
        Odometry, 'odom', lambda m: arrivals.append((time.monotonic(), m)), qos.RECORDER)
    pub = probe.node.create_publisher(WrenchStamped, 'force_setpoint', qos.CONTROL)
    plant = launch('lgvi_plant', '-p', 'mode:=realtime', '-p', 't_final:=0.0')
    probe.matched(odom_sub)
    wait_until(lambda: pub.get_subscription_count() > 0, 20, 'the plant to hear commands')
    k = 0

    def command(push: float):
        nonlocal k
        msg = WrenchStamped()
        msg.header.stamp = cv.to_time(k * DT_NS)
        msg.wrench.force.x, msg.wrench.force.z = push * mass, 9.81 * mass
        pub.publish(msg)
        k += 1
    command(1.0)                                  # answers t = 0: the plant runs
    wait_until(lambda: len({cv.from_time(m.header.stamp) for _, m in list(arrivals)}) > 20,
               20, 'the plant to run')
    os.kill(plant.proc.pid, signal.SIGSTOP)
    try:
        time.sleep(0.1)                           # what was on its way has come
        stopped = time.monotonic()
        for _ in range(queued):
            command(1.0)
        command(-1.0)
        time.sleep(0.3)
    finally:
        os.kill(plant.proc.pid, signal.SIGCONT)
    wait_until(lambda: sum(t > stopped for t, _ in list(arrivals)) > 20, 20,
               'odometry after the stall')
    before = [m for t, m in list(arrivals) if t <= stopped]
    after = [m for t, m in list(arrivals) if t > stopped]
    v = [cv.odometry_to_state(m).velocity[0] for m in [before[-1]] + after[:20]]
    pushes = list(np.sign(np.diff(v)))            # each step's x acceleration: +1 or -1
    # the stall's first steps may hold an older command: the timer, overdue, may step before
    # the plant's DDS threads have put the 401 in its queue (before: one a wake, 15-17 steps)
    first = pushes.index(-1.0) if -1.0 in pushes else len(pushes)
    assert first <= 2 and set(pushes[first:]) == {-1.0}, pushes
    fault_matrix.add('timing', f'realtime plant stopped 0.4 s (SIGSTOP) while {queued + 1} '
                     'commands came, the last one different', None,
                     'flies the newest command from the step after the stall on (each step '
                     'takes the commands queued since the last), never the backlog in order')
