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
Start the three nodes as separate processes, record the run, stop them, read the bag.

This is what ``ros2 launch`` would do, written out because launch is not on PyPI: every node
is its own process started as ``<prefix>/lib/dftc_ros/<node> --ros-args --params-file ...``;
this process records every topic into a rosbag2 (MCAP) bag and supervises the children. A
child that dies ends the run within RUN_POLL seconds, naming it and its last log lines;
whatever happens, every child is stopped (SIGINT, then SIGTERM, then SIGKILL).

A run cannot mix with another or lose data unseen:

* it runs on a DDS domain of its own (:func:`dftc_ros.sim.domain.claimed_domain`) unless
  told one, and a publisher on a topic of the loop that is not the run's own node (another
  run, a stray node) ends it with exit 1, naming that node;
* the children get SIGTERM when this process dies, even by ``kill -9``
  (``PR_SET_PDEATHSIG``), and the bag is flushed every second (``dftc_sim --recover BAG``
  completes one whose writer was killed);
* SIGINT, SIGTERM and SIGHUP only ask the run to stop: the supervision loop stops it, and a
  second signal during the clean-up does not cut it short;
* a disk too small for the run's estimate is refused before anything starts, a write that
  fails (disk full) ends the run, and so does a sample that the recorder lost (its queues
  overflowed while it was stalled), saying how many of each topic.
"""

from __future__ import annotations

import ctypes
import errno
import json
import math
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import threading
import time

from dftc_ros.config import run_nodes, scenario_of, write_params
from dftc_ros.core.errors import InvalidParameterError, PreviewError
from dftc_ros.core.phase import dropped_samples, RunSettings
from dftc_ros.core.settings import steps_for
from dftc_ros.core.simulate import Run
from dftc_ros.core.timing import dt_nanoseconds, sample_index, sample_stamp
from dftc_ros.sim import RunFailedError, UsageError
from dftc_ros.sim.cases import config_dir
from dftc_ros.sim.domain import claimed_domain

RUN_POLL = 0.05        # s between supervision checks
STOP_GRACE = (4.0, 2.0)  # s to wait after SIGINT, then after SIGTERM, before SIGKILL
GRAPH_POLL = 0.2       # s between checks for a foreign publisher on the loop's topics
#: Disk space a run needs per step, bytes: its bag (2.8 kB a step for the bundled configs, with
#: the views' topics) and run.csv (0.45 kB), doubled; and a fixed allowance for logs, plots
#: and the rest.
BYTES_PER_STEP, BYTES_FIXED = 6144, 16 * 2**20
#: Which node of the run publishes each topic of the loop ('plant': the run's plant).
LOOP_PUBLISHERS = {'odom': 'plant', 'force_setpoint': 'fts_controller',
                   'reference': 'trajectory_publisher', 'certificate': 'fts_controller',
                   'clock': 'plant'}
#: rotorpy_plant publishes odometry at its own rate: this many bytes a step more per odom
#: (a recorded Odometry is 0.8 kB; 6.1 kB a step at 500 Hz and Δt = 0.01 s, measured).
ODOM_BYTES = 1600
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'  # rmw's name for an endpoint of a node not yet known
UNKNOWN_GRACE = 3.0    # s a loop publisher may stay nameless before it counts as foreign
DEAF_AFTER = 5.0      # s of a running loop with no step heard (at least the plant's
#                       force_timeout + 1 s: a plant that gives up first says why itself)
PER_STEP = ('odom', 'force_setpoint', 'certificate')  # once a step (reference: windows)
MATCH_SETTLE = 0.5     # s after the recorder saw the controller's publishers, before ~/start


def dds_environment() -> None:
    """Set the Fast DDS discovery profile of a run, unless one is already chosen."""
    if 'FASTRTPS_DEFAULT_PROFILES_FILE' not in os.environ:
        profile = config_dir() / 'fastdds_discovery.xml'
        if profile.exists():
            os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)


def node_command(name: str) -> list[str]:
    """How ``ros2 run dftc_ros <name>`` would start the node."""
    found = shutil.which(name)
    if found is None:
        candidate = Path(sys.prefix) / 'lib' / 'dftc_ros' / name
        found = str(candidate) if candidate.exists() else None
    return [found] if found else [sys.executable, '-m', f'dftc_ros.nodes.{name}']


def die_with_parent():
    """
    Return a ``preexec_fn`` that has Linux send the child SIGTERM when its parent dies, or None.

    ``prctl(PR_SET_PDEATHSIG)`` is kept across ``exec``, so it holds for the node executable;
    it fires when the *thread* that started the child ends, so start nodes from the thread
    that supervises them. A parent that died before the call leaves the child to exit at
    once. The function only calls into libc: nothing in it takes a lock another thread of
    the parent might hold at the fork.
    """
    if not sys.platform.startswith('linux'):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    parent, sigterm = os.getpid(), int(signal.SIGTERM)

    def preexec():
        prctl(PR_SET_PDEATHSIG, sigterm, 0, 0, 0)
        if os.getppid() != parent:
            os._exit(1)
    return preexec


class NodeProcess:
    """
    One node in its own process (own session, so a terminal Ctrl-C reaches us first).

    The node gets SIGTERM if this process dies without stopping it (:func:`die_with_parent`).
    """

    def __init__(self, name: str, args: list[str], log_path: Path, env: dict):
        self.name = name
        self.log_path = log_path
        self.log = open(log_path, 'wb')
        self.proc = subprocess.Popen(node_command(name) + args, stdout=self.log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     env=env, start_new_session=True,
                                     preexec_fn=die_with_parent())

    def exited(self):
        return self.proc.poll()

    def tail(self, lines: int = 8) -> str:
        self.log.flush()
        try:
            text = self.log_path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join('    ' + line for line in text[-lines:])

    def cpu_seconds(self) -> float | None:
        """User + system CPU time the process has used so far (Linux /proc), s."""
        try:
            fields = Path(f'/proc/{self.proc.pid}/stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            return None
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')

    def stop(self):
        """SIGINT, then SIGTERM, then SIGKILL; returns the exit code."""
        stop_all([self])
        return self.proc.poll()

    def signal(self, sig) -> None:
        """Send ``sig`` to the node's process group, if it still runs."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass


def stop_all(processes) -> None:
    """Stop nodes together: SIGINT to all, wait, then SIGTERM, then SIGKILL to the rest."""
    for sig, grace in ((signal.SIGINT, STOP_GRACE[0]), (signal.SIGTERM, STOP_GRACE[1]),
                       (signal.SIGKILL, 5.0)):
        running = [p for p in processes if p.proc.poll() is None]
        if not running:
            break
        for process in running:
            process.signal(sig)
        deadline = time.monotonic() + grace
        for process in running:
            try:
                process.proc.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
    for process in processes:
        process.log.close()


class Progress:
    """A bar of sim time / t_final on a terminal, a line every 10 % otherwise."""

    def __init__(self, label: str, total: int, quiet: bool = False):
        self.label, self.total, self.quiet = label, max(total, 1), quiet
        self.tty = sys.stderr.isatty()
        self.shown = -1

    def update(self, k: int, dt: float):
        if self.quiet:
            return
        fraction = min(k / self.total, 1.0)
        if self.tty:
            bar = '#' * int(30 * fraction)
            sys.stderr.write(f'\r{self.label} [{bar:<30}] {k * dt:7.2f}/{self.total * dt:g} s')
            sys.stderr.flush()
        elif int(fraction * 10) > self.shown:
            self.shown = int(fraction * 10)
            print(f'{self.label} {k * dt:.2f}/{self.total * dt:g} s', file=sys.stderr,
                  flush=True)

    def done(self):
        if self.tty and not self.quiet:
            sys.stderr.write('\n')


def recorded_topics(namespace: str):
    from dftc_ros.sim.recorder import Topic, view_topics
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rcl_interfaces.msg import Log
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    ns = namespace.rstrip('/')
    return [Topic(f'{ns}/odom', 'nav_msgs/msg/Odometry', Odometry),
            Topic(f'{ns}/force_setpoint', 'geometry_msgs/msg/WrenchStamped', WrenchStamped),
            Topic(f'{ns}/reference', 'trajectory_msgs/msg/MultiDOFJointTrajectory',
                  MultiDOFJointTrajectory),
            Topic(f'{ns}/certificate', 'std_msgs/msg/Float64MultiArray', Float64MultiArray),
            Topic(f'{ns}/clock' if ns else '/clock', 'rosgraph_msgs/msg/Clock', Clock),
            Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', DiagnosticArray),
            Topic('/rosout', 'rcl_interfaces/msg/Log', Log),
            Topic(f'{ns}/accel_setpoint', 'geometry_msgs/msg/Vector3Stamped', Vector3Stamped),
            *view_topics(ns)]


def ros_run(params: dict, out, label: str = '', timeout: float = 120.0,
            namespace: str = '', quiet: bool = False, domain: int | None = None,
            plant: str = 'lgvi_plant') -> Run:
    """
    Run one scenario through the three node processes and return it as read from the bag.

    ``params`` is {node: settings} (``dftc_ros.config.load_params``). Writes
    ``out/params.yaml`` (what the nodes were given), ``out/logs/<node>.log``, the bag
    ``out/bag`` (rosbag2, MCAP) and ``out/timing.json``. ``domain`` is the ROS_DOMAIN_ID of
    the run; None picks a free one (:func:`dftc_ros.sim.domain.claimed_domain`), whatever
    the environment says. ``namespace`` puts the three nodes and their topics under it.
    ``plant`` is ``lgvi_plant`` or ``rotorpy_plant`` (lockstep; the controller samples on its
    timer under its /clock and answers first at t_1, so the run holds k = 1 ... N).

    Raises
    ------
    InvalidParameterError
        If the settings do not fit together (``core.simulate.Scenario``).
    UsageError
        If ``t_final`` is 0: the nodes would run until stopped.
    RunFailedError
        If there is not room on the disk for the run, a node exits early, another node
        publishes on a topic of the loop, the bag cannot be written, the recorder lost
        samples, the run exceeds ``timeout`` s, or the bag lacks a sample.
    KeyboardInterrupt
        After SIGINT, SIGTERM or SIGHUP, once every node is stopped and the bag closed.

    """
    from dftc_ros.ros import qos as qos_profiles
    from dftc_ros.sim.recorder import (
        BagRecorder,
        header_stamp_ns,
        missing_samples,
        per_topic,
        read_samples,
        run_from_bag,
        spin_recording,
    )
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import deserialize_message
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    out = Path(out)
    rotorpy = plant == 'rotorpy_plant'
    nodes = run_nodes(plant)
    if rotorpy:
        from dftc_ros.sim.quadrotor import rotorpy_scenario
        params = dict(params, rotorpy_plant=params['rotorpy_plant'].changed(
            {'mode': 'lockstep'}, running=False))
        plant_settings = rotorpy_scenario(params)[0]  # checked: dt, mass, sampling
    else:
        plant_settings = scenario_of(params).plant  # checked: one dt, at least one step
        if params['fts_controller'].sampling == 'timer':
            raise InvalidParameterError(
                'fts_controller.sampling = timer does not fit lgvi_plant in lockstep: a timer '
                'under /clock ticks first at t_1, and the plant waits for the answer to t_0 '
                '(use sampling: odometry, or the plant in realtime with dftc_bringup)')
    dt, t_final = plant_settings.dt, plant_settings.t_final
    first = 1 if rotorpy else 0  # the first sample the controller answers
    if not t_final > 0.0:
        raise UsageError('a dftc_sim run needs t_final > 0 s (0 runs the nodes until stopped)')
    steps = steps_for(t_final, dt)
    odom_per_step = (math.ceil(plant_settings.odom_rate * dt) if rotorpy else 1)
    check_disk_space(out, steps, (odom_per_step - 1) * ODOM_BYTES)
    (out / 'logs').mkdir(parents=True, exist_ok=True)
    bag_path = out / 'bag'
    if bag_path.exists():
        shutil.rmtree(bag_path)
    dt_ns = dt_nanoseconds(dt)
    last_ns = sample_stamp(steps, dt_ns)
    # the plant's injected dropout (one run of samples): no odometry, no answer, not lost
    dropped = dropped_samples(RunSettings.of(plant_settings), steps)
    if steps in dropped:
        raise InvalidParameterError(
            f'lgvi_plant.odom_dropout_start/duration drop the last sample (t = {t_final:g} s): '
            'the run would never end; end the dropout before t_final')
    params_file = out / 'params.yaml'
    write_params({name: params[name] for name in nodes}, params_file,
                 sim_time={plant: False})
    ns = namespace.rstrip('/')
    progress = Progress(label or 'dftc_sim', steps, quiet)
    state = {'k': 0, 'done': threading.Event(), 'signal': None, 'gap': None, 'deaf': None,
             'clock': None, 'ticks': 0}
    deaf_after = max(DEAF_AFTER, params[plant].force_timeout + 1.0)
    clock_topic = f'{ns}/clock' if ns else '/clock'
    force_topic, odom_topic = f'{ns}/force_setpoint', f'{ns}/odom'
    last_k = {force_topic: first - 1, odom_topic: -1}

    certificate_topic = f'{ns}/certificate'
    last_seen = {force_topic: False, certificate_topic: False}

    def on_message(topic, data):
        if topic == clock_topic and data != state['clock']:   # a step (a re-send repeats)
            state['clock'], state['ticks'] = data, state['ticks'] + 1
        if topic in last_k:  # each comes once per step, in order: a jump is a lost sample
            stamp = header_stamp_ns(data)
            try:
                k = sample_index(stamp, dt_ns)
            except PreviewError:   # off the grid: the bag's reader refuses it, naming it
                k = last_k[topic]
            if (k > last_k[topic] + 1 and state['gap'] is None
                    and not (last_k[topic] + 1 in dropped and k - 1 in dropped)):
                state['gap'] = (topic, last_k[topic] + 1, k - 1)
                state['gap_seen'] = time.monotonic()
            last_k[topic] = max(last_k[topic], k)
        # The run is complete when the last force AND its certificate are in the bag.
        if topic == force_topic:
            state['k'] = max(state['k'], last_k[topic])  # progress only: no grid check
            last_seen[topic] = last_seen[topic] or stamp >= last_ns
        elif topic == certificate_topic:
            state['certificate'] = data  # they come in order: the latest has the largest t
        if last_seen[force_topic] and not last_seen[certificate_topic] and 'certificate' in state:
            # decoded only from the last force on: certificate k goes out after force k
            t = deserialize_message(state['certificate'], Float64MultiArray).data[0]  # 't'
            last_seen[certificate_topic] = round(t * 1e9) >= last_ns
        if all(last_seen.values()):
            state['done'].set()

    dds_environment()  # the recorder's, and the nodes' below
    context = rclpy.Context()
    # The first participant of the run is the recorder's: created under the picker's lock,
    # so a dftc_sim that picks at the same moment sees the domain taken.
    with claimed_domain(domain) as domain_id:
        rclpy.init(context=context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node('dftc_sim_recorder', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    recorder = BagRecorder(node, bag_path, recorded_topics(ns),
                           lambda topic: qos_profiles.RECORDER, on_message)
    stop_recording = threading.Event()
    spinner = threading.Thread(target=spin_recording, args=(executor, recorder, stop_recording),
                               daemon=True)
    spinner.start()
    env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0',
               ROS_DOMAIN_ID=str(domain_id))
    if not quiet:
        print(f'{label or "dftc_sim"}: ROS_DOMAIN_ID={domain_id}'
              + (f', namespace {ns}' if ns else ''), file=sys.stderr, flush=True)
    processes = []
    loop_topics = [t.name for t in recorded_topics(ns)[:5]]
    # with rotorpy_plant the controller answers nothing before ~/start (its timer ticks
    # on the plant's /clock, which stays at 0, so there is no t_0 to answer): what it
    # publishes must be matched instead of heard
    answers = [f'{ns}/force_setpoint', f'{ns}/certificate', f'{ns}/accel_setpoint']
    heard_first = [t for t in loop_topics if not rotorpy or t not in answers]
    handled = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    previous = {sig: signal.getsignal(sig) for sig in handled}

    def on_signal(signum, frame):
        # Never raise here: an exception thrown into the clean-up below would cut it short.
        if state['signal'] is None:
            state['signal'] = signum
            state['done'].set()
        elif not quiet:
            print('dftc_sim: still stopping the nodes and closing the bag', file=sys.stderr,
                  flush=True)

    if threading.current_thread() is threading.main_thread():
        for sig in handled:
            signal.signal(sig, on_signal)
    graph_checked = [0.0]
    nameless = {}  # endpoint GID: when a loop publisher without a node name was first seen

    def check(doing):
        if state['signal'] is not None:
            raise KeyboardInterrupt
        if recorder.error is not None:
            raise RunFailedError(_write_failure(recorder.error, bag_path, state['k'] * dt))
        now = time.monotonic()
        if now - graph_checked[0] >= GRAPH_POLL:
            graph_checked[0] = now
            for gid, words in foreign_publishers(node, ns, plant):
                if words is None and now - nameless.setdefault(gid, now) > UNKNOWN_GRACE:
                    words = (f'a publisher of no known node on a topic of the loop (GID {gid}, '
                             f'nameless for {UNKNOWN_GRACE:g} s)')
                if words is not None:
                    raise RunFailedError(
                        f'{words} (ROS_DOMAIN_ID={domain_id}); a run needs its topics to '
                        'itself: another run or a stray node is on its domain and namespace')
        _check(processes, deadline, doing)

    launched = time.monotonic()
    deadline = launched + timeout
    try:
        for name in nodes:
            args = ['--ros-args', '--params-file', str(params_file)]
            if ns:  # each vehicle runs on its own clock: /clock is global otherwise
                args += ['-r', f'__ns:={ns}', '-r', f'/clock:={ns}/clock']
            if name == plant:
                args += ['-p', 'autostart:=false']
            processes.append(NodeProcess(name, args, out / 'logs' / f'{name}.log', env))
        start = node.create_client(Trigger, f'{ns}/{plant}/start')
        # The plant publishes sample 0 until ~/start and the loop answers it: start only when
        # the recorder has received it on every topic of the loop, so it misses nothing.
        matched_since = None
        while True:
            unmatched = [t for t in answers if t not in heard_first
                         and node.count_publishers(t) < 1]
            if recorder.heard(heard_first) and start.service_is_ready() and not unmatched:
                matched_since = matched_since or time.monotonic()
                # a publisher seen here may not have seen the recorder's reader yet
                if not rotorpy or time.monotonic() - matched_since > MATCH_SETTLE:
                    break
            silent = ', '.join(recorder.silent(heard_first) + unmatched) or 'the ~/start service'
            check(f'waiting for {silent}')
            time.sleep(RUN_POLL)
        graph_checked[0] = 0.0
        check('starting')  # every publisher of the loop is known by now
        future = start.call_async(Trigger.Request())
        started = time.monotonic()
        cpu_at_start = {p.name: p.cpu_seconds() or 0.0 for p in processes}
        own_cpu_at_start = time.process_time()  # the recorder's thread, and this one
        # done: the last sample is in, or a signal came
        heard, quiet_since = -1, time.monotonic()
        woke = quiet_since
        while not state['done'].is_set():
            check(f'running (sim time {state["k"] * dt:.2f} s)')
            if state['gap'] is not None and lost_all_told(state, last_k):
                break
            progress.update(state['k'], dt)
            state['done'].wait(RUN_POLL)
            now = time.monotonic()
            # silence: no new step (a sample of a per-step topic, or a new /clock: a dropout
            # steps on /clock alone; a failsafe output off the grid or /diagnostics is no
            # step), counted from the last one, or from this loop's own last wake if
            # dftc_sim itself was stopped or starved in between (its backlog is then due)
            progressed = sum(last_k.values()) + state['ticks']
            if progressed != heard or now - woke > 10 * RUN_POLL:
                heard, quiet_since = progressed, now
            woke = now
            if now - quiet_since > deaf_after:
                # a stopped node the others wait for (nothing times out in lockstep), or a
                # recorder deaf to the loop: a dftc_sim stopped for seconds can lose its Fast
                # DDS shared-memory port (the nodes' writers recreate a port whose reader does
                # not answer them; 2 in 16 runs of a 4 s SIGSTOP here, on the LOCALHOST range,
                # where rmw_fastrtps always adds shared memory)
                state['deaf'] = min(last_k.values())
                break
        graph_checked[0] = 0.0
        check('finishing')  # a signal, a failed write, a foreign publisher at the very end
        if state['gap'] is None and state['deaf'] is None:
            progress.update(steps, dt)
        progress.done()
        del future
        wall = time.monotonic() - started
        timing = {'startup_s': started - launched, 'steps': steps, 'wall_time_s': wall,
                  'steps_per_second': steps / wall, 'domain_id': domain_id, 'namespace': ns,
                  'cpu_seconds': {**{p.name: (p.cpu_seconds() or 0.0) - cpu_at_start[p.name]
                                     for p in processes},
                                  'dftc_sim': time.process_time() - own_cpu_at_start}}
    finally:
        stop_all(processes)
        if any((p.proc.returncode or 0) < 0 for p in processes):
            remove_stale_shared_memory()  # a killed node leaves its segments behind
        # The spinning thread must be gone before its node and context are destroyed: doing
        # it the other way round can crash the process in rclpy's C layer.
        stop_recording.set()
        executor.shutdown(timeout_sec=10.0)
        spinner.join(10.0)
        if not spinner.is_alive():
            recorder.drain()  # what the nodes sent before they stopped
        recorder.close()
        if not spinner.is_alive():
            node.destroy_node()
            context.try_shutdown()
        if threading.current_thread() is threading.main_thread():
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    if state['signal'] is not None:  # came during the clean-up of a run that had ended
        raise KeyboardInterrupt
    if recorder.error is not None:
        raise RunFailedError(_write_failure(recorder.error, bag_path, state['k'] * dt))
    if state['deaf'] is not None or state['gap'] is not None:
        samples = read_samples(bag_path, ns, dt)
        per_step = {name: samples[name] for name in PER_STEP}
    if state['deaf'] is not None:
        missing = missing_samples(per_step, steps, dropped=dropped)
        if any(missing.values()):  # else the drain completed the bag
            raise RunFailedError(
                f'the recorder heard nothing of the loop for {deaf_after:g} s after k = '
                f'{state["deaf"]}: a node stopped, or the recorder lost the stream (was '
                f'dftc_sim stopped?); the bag lacks {per_topic(missing, steps)}; the run was '
                'stopped')
    if state['gap'] is not None:
        topic, first, last = state['gap']
        # up to the last step the loop's three per-step topics all reached (reference comes
        # in windows that reach ahead), and at least to the gap's end: the loop ran on to it
        # (a bag whose forces stop before the gap counted 0 lost: a CI run here)
        upto = max(last, min(max(k, default=-1) for k in per_step.values()))
        missing = missing_samples(per_step, upto, dropped=dropped)
        raise RunFailedError(
            f'the recorder lost samples while the loop ran on (first {topic} k = {first} ... '
            f'{last}; its queues hold {qos_profiles.RECORDER.depth}, was dftc_sim stopped or '
            f'starved?): {per_topic(missing, upto)}; the run was stopped')
    (out / 'timing.json').write_text(json.dumps(timing, indent=2) + '\n')
    return run_from_bag(bag_path, ns, dt, t_final, params['fts_controller'].scheme, first,
                        dropped)


def lost_all_told(state: dict, last_k: dict, settle: float = 0.25,
                  limit: float = 2.0) -> bool:
    """
    After a lost sample: True once every watched topic has passed the gap, plus ``settle``.

    A recorder that resumes gets the samples its writers still hold one topic after the
    other (a retransmission each); stopping at the first gap would count the others' late
    samples as lost. ``limit`` s after the gap was seen it stops regardless.
    """
    waited = time.monotonic() - state['gap_seen']
    if waited > limit:
        return True
    if min(last_k.values()) <= state['gap'][2] + 1:
        state['caught_up'] = None
        return False
    state['caught_up'] = state.get('caught_up') or time.monotonic()
    return time.monotonic() - state['caught_up'] >= settle


def check_disk_space(out: Path, steps: int, extra_per_step: int = 0) -> None:
    """
    Refuse a run whose estimated outputs do not fit on the disk of ``out``.

    Raises
    ------
    RunFailedError
        If the free space is below ``steps`` × BYTES_PER_STEP + BYTES_FIXED.

    """
    probe = Path(out).absolute()
    while not probe.exists():
        probe = probe.parent
    need = steps * (BYTES_PER_STEP + extra_per_step) + BYTES_FIXED
    free = shutil.disk_usage(probe).free
    if free < need:
        raise RunFailedError(f'not enough disk space for the run in {out}: {steps} steps need '
                             f'about {need / 1e6:.0f} MB, {free / 1e6:.0f} MB are free')


def foreign_publishers(node, namespace: str,
                       plant: str = 'lgvi_plant') -> list[tuple[str, str | None]]:
    """
    (endpoint GID, words) of each publisher of a loop topic that is not the run's own node.

    The words read ``a second publisher on /force_setpoint: node /probe (the run's is
    /fts_controller)``, from the DDS graph (``Node.get_publishers_info_by_topic``). A
    publisher whose node the graph does not know yet (rmw names it ``_NODE_NAME_UNKNOWN_``
    until the participant's node list arrives, and forever for a plain DDS writer) has None
    as its words: the caller decides how long to wait for its name.
    """
    ns = namespace.rstrip('/')
    found = []
    for topic, owner in LOOP_PUBLISHERS.items():
        owner = plant if owner == 'plant' else owner
        name = f'{ns}/{topic}'
        for info in node.get_publishers_info_by_topic(name):
            gid = bytes(info.endpoint_gid).hex()
            if info.node_name == UNKNOWN_NODE:
                found.append((gid, None))
                continue
            who = f'{info.node_namespace.rstrip("/")}/{info.node_name}'
            if who != f'{ns}/{owner}':
                found.append((gid, f"a second publisher on {name}: node {who} (the run's is "
                                   f'{ns}/{owner})'))
    return found


def _write_failure(error: OSError, bag_path: Path, sim_time: float) -> str:
    reason = error.strerror or str(error)
    if error.errno in (errno.ENOSPC, errno.EDQUOT):
        reason = 'no space left on the device'
    return (f'cannot write the bag {bag_path}: {reason}; the run was stopped at sim time '
            f'{sim_time:.2f} s, what was written stays there (make room, then '
            f'dftc_sim --recover {bag_path})')


def stale_shared_memory(directory='/dev/shm') -> list[Path]:
    """
    Fast DDS shared-memory lock files that no live process holds.

    Fast DDS keeps each segment ``fastrtps_*`` with a lock file ``fastrtps_*_el`` that its
    owning process holds locked (flock) while it lives. A process killed with SIGKILL leaves
    both behind: a lock file that can be locked now has no owner.
    """
    import fcntl
    stale = []
    for lock in Path(directory).glob('fastrtps_*_el'):
        try:
            fd = os.open(lock, os.O_RDWR)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
            stale.append(lock)
        except OSError:
            pass  # held: its owner is alive
        finally:
            os.close(fd)
    return stale


def remove_stale_shared_memory(directory='/dev/shm') -> list[str]:
    """Delete the segments and lock files of :func:`stale_shared_memory`; return their names."""
    removed = []
    for lock in stale_shared_memory(directory):
        for path in (lock.with_name(lock.name[:-3]), lock):
            try:
                path.unlink()
                removed.append(path.name)
            except FileNotFoundError:
                pass
    return removed


def spin_quietly(executor) -> None:
    """``executor.spin()`` for a background thread: a shutdown race ends it, not a traceback."""
    from rclpy.executors import ExternalShutdownException
    try:
        executor.spin()
    except (ExternalShutdownException, RuntimeError):
        pass  # the context went down under a take or a wait: the thread is done either way


def _check(processes, deadline, doing):
    for process in processes:
        code = process.exited()
        if code is not None:
            raise RunFailedError(f'node {process.name} exited with code {code} while {doing}; '
                                 f'its last log lines:\n{process.tail()}')
    if time.monotonic() > deadline:
        raise RunFailedError(f'timed out while {doing}')
