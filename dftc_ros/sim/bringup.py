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
``dftc_bringup``: the three nodes up in realtime, supervised, until Ctrl-C (``ros2 launch``).

Examples
--------
    dftc_bringup                                        # one vehicle, config/enu_helix.yaml
    dftc_bringup --params-file paper_dt0p01.yaml --set fts_controller:beta:=0.02
    dftc_bringup --namespace uav1 --namespace uav2      # two vehicles, each with its clock
    dftc_bringup --record results/live                  # and a rosbag2 bag of every topic
    dftc_bringup --nodes fts_controller trajectory_publisher   # your own plant or odometry
    dftc_bringup --plant rotorpy                        # rotorpy's quadrotor, wall clock

Each node is its own process, started as ``ros2 run`` would, with ``--ros-args
--params-file F`` and, per vehicle, ``-r __ns:=/NS -r /clock:=/NS/clock``. The plant runs in
realtime (``mode:=realtime``, ``t_final:=0.0``: until stopped); the other nodes follow its
``/clock`` (``use_sim_time:=true``). With ``--plant rotorpy`` the plant is ``rotorpy_plant``
(``config/rotorpy_helix.yaml`` unless ``--params-file`` says otherwise), its odometry
stamped with the wall clock, and the controller samples on its own timer on the wall clock
(``sampling:=timer``, ``use_sim_time:=false``), as next to a real vehicle.
``--set NODE:NAME:=VALUE`` passes ``-p NAME:=VALUE`` to
that node (every vehicle's), ``--ros-arg NODE:ARG`` any other ROS argument. A node that dies
is started again (at most ``--restarts`` times, with its last log lines printed); Ctrl-C or
SIGTERM stops every node (SIGINT, then SIGTERM, then SIGKILL) and the recorder, leaving no
process behind; the nodes also die with this process (``PR_SET_PDEATHSIG``).

Exit codes: 0 stopped by a signal, 1 a node kept dying, 2 a mistake in the arguments.

"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import sys
import time

from dftc_ros.config import load_params, NODES, parse_value, run_nodes
from dftc_ros.core.errors import DftcError
from dftc_ros.sim import UsageError
from dftc_ros.sim.cases import resolve_params_file
from dftc_ros.sim.orchestrate import dds_environment, NodeProcess, stop_all

POLL = 0.1  # s between supervision checks
#: What the bring-up gives each node on top of the parameters file.
LIVE = {'lgvi_plant': ['-p', 'mode:=realtime', '-p', 't_final:=0.0'],
        'fts_controller': ['-p', 'use_sim_time:=true'],
        'trajectory_publisher': ['-p', 'use_sim_time:=true']}
#: The same with rotorpy_plant: everything on the wall clock, the controller on its timer.
LIVE_ROTORPY = {'rotorpy_plant': ['-p', 'mode:=realtime', '-p', 't_final:=0.0',
                                  '-p', 'use_sim_time:=false'],
                'fts_controller': ['-p', 'use_sim_time:=false', '-p', 'sampling:=timer'],
                'trajectory_publisher': ['-p', 'use_sim_time:=false']}


def node_arguments(node: str, params_file: Path, namespace: str, sets: list[str],
                   ros_args: list[str], live: dict | None = None) -> list[str]:
    """Return the ``--ros-args`` of one node of one vehicle."""
    args = ['--ros-args', '--params-file', str(params_file), *(live or LIVE).get(node, [])]
    if namespace:
        args += ['-r', f'__ns:={namespace}', '-r', f'/clock:={namespace}/clock']
    for item in sets:
        target, _, assignment = item.partition(':')
        if target == node:
            args += ['-p', assignment]
    for item in ros_args:
        target, _, arg = item.partition(':')
        if target == node:
            args += arg.split()
    return args


def check_overrides(sets: list[str], ros_args: list[str]) -> None:
    """Refuse --set / --ros-arg items that name no node or are not NAME:=VALUE."""
    for item in sets + ros_args:
        node, sep, rest = item.partition(':')
        if not sep or node not in NODES or not rest:
            raise UsageError(f'{item!r}: expected NODE:NAME:=VALUE (--set) or NODE:ARG '
                             f'(--ros-arg) with NODE one of {", ".join(NODES)}')
    for item in sets:
        name, sep, _ = item.partition(':')[2].partition(':=')
        if not sep or not name:
            raise UsageError(f'--set {item!r}: expected NODE:NAME:=VALUE')


def model_overrides(sets: list[str]) -> dict:
    """Return the controller's ``mass`` and ``gravity`` among --set items, as rcl reads them."""
    found = {}
    for item in sets:
        node, _, assignment = item.partition(':')
        name, _, value = assignment.partition(':=')
        if node == 'fts_controller' and name in ('mass', 'gravity'):
            found[name] = parse_value(value, f'--set {item!r}')
    return found


def namespace_of(name: str) -> str:
    """'/uav1' for 'uav1' or '/uav1'; '' for none; a UsageError for what ROS refuses."""
    name = '/' + name.strip('/') if name.strip('/') else ''
    for part in name.strip('/').split('/') if name else ():
        if not part or not (part[0].isalpha() or part[0] == '_') or not all(
                c.isalnum() or c == '_' for c in part):
            raise UsageError(f'namespace {name!r} is not a valid ROS name')
    return name


class Supervisor:
    """The node processes of every vehicle; restarts the dead, stops all on request."""

    def __init__(self, specs: list[tuple[str, str, list[str]]], logs: Path, env: dict,
                 restarts: int, say):
        self.specs, self.logs, self.env, self.say = specs, logs, env, say
        self.restarts = restarts
        self.started = {}                 # (namespace, node) -> [NodeProcess, restarts]
        self.stop_requested = False

    def start(self, namespace: str, node: str, args: list[str], count: int = 0):
        tag = (namespace.strip('/').replace('/', '_') + '_' if namespace else '') + node
        log = self.logs / f'{tag}.log'
        self.started[(namespace, node)] = [NodeProcess(node, args, log, self.env), count]

    def run(self) -> int:
        for namespace, node, args in self.specs:
            self.start(namespace, node, args)
        vehicles = ', '.join(sorted({ns or '/' for ns, _, _ in self.specs}))
        self.say(f'up: {len(self.specs)} nodes ({vehicles}); logs in {self.logs}; Ctrl-C '
                 'stops them')
        code = 0
        while not self.stop_requested:
            time.sleep(POLL)
            for (namespace, node), entry in list(self.started.items()):
                process, count = entry
                if process.exited() is None or self.stop_requested:
                    continue
                where = f'{namespace or ""}/{node}'
                if count >= self.restarts:
                    self.say(f'{where} exited with code {process.exited()} and was restarted '
                             f'{count} times; stopping everything. Its last lines:\n'
                             f'{process.tail()}')
                    code, self.stop_requested = 1, True
                    break
                self.say(f'{where} exited with code {process.exited()}; starting it again '
                         f'({count + 1}/{self.restarts}). Its last lines:\n{process.tail()}')
                args = next(a for ns, n, a in self.specs if (ns, n) == (namespace, node))
                self.start(namespace, node, args, count + 1)
        stop_all([entry[0] for entry in self.started.values()])
        return code


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='dftc_bringup', description=__doc__.lstrip().splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog='\n'.join(__doc__.lstrip().splitlines()[2:11]))
    p.add_argument('--params-file', default=None,
                   help='a ROS 2 parameters YAML for the nodes (a path, or a bundled config '
                        'by name; default enu_helix.yaml, rotorpy_helix.yaml with --plant '
                        'rotorpy)')
    p.add_argument('--plant', choices=('lgvi', 'rotorpy'), default='lgvi',
                   help="the vehicle: lgvi (the paper's point mass, default) or rotorpy "
                        "(rotorpy's quadrotor on the wall clock)")
    p.add_argument('--namespace', action='append', default=[],
                   help='one vehicle per namespace (repeat for several); default: the root')
    p.add_argument('--nodes', nargs='+', default=None, choices=NODES,
                   help='which nodes to bring up (default: lgvi_plant, fts_controller, '
                        'trajectory_publisher; rotorpy_plant is the other plant)')
    p.add_argument('--set', action='append', default=[], metavar='NODE:NAME:=VALUE',
                   help='a parameter for one node (repeatable)')
    p.add_argument('--ros-arg', action='append', default=[], metavar='NODE:ARG',
                   help='any other ROS argument for one node, e.g. '
                        '"lgvi_plant:-r odom:=odom_true"')
    p.add_argument('--record', metavar='DIR', help='record every topic into DIR/bag (rosbag2, '
                                                   'MCAP) until stopped')
    p.add_argument('--logs', metavar='DIR', help='node logs here (default: a temporary folder)')
    p.add_argument('--restarts', type=int, default=3,
                   help='times a node that dies is started again (default 3)')
    p.add_argument('--domain', type=int, help="ROS_DOMAIN_ID (default: the environment's)")
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)

    def say(text):
        print(f'dftc_bringup: {text}', file=sys.stderr, flush=True)
    try:
        check_overrides(args.set, args.ros_arg)
        namespaces = [namespace_of(n) for n in args.namespace] or ['']
        if len(set(namespaces)) != len(namespaces):
            raise UsageError('a namespace is given twice')
        rotorpy = args.plant == 'rotorpy'
        params_file = resolve_params_file(args.params_file or (
            'rotorpy_helix.yaml' if rotorpy else 'enu_helix.yaml')).resolve()
        nodes = args.nodes or list(run_nodes('rotorpy_plant' if rotorpy else 'lgvi_plant'))
        for namespace in namespaces:         # the nodes would refuse it: say so now
            params = load_params(params_file, namespace=namespace or '/')
            if rotorpy:                      # the controller's model must be the vehicle
                from dftc_ros.sim.quadrotor import check_vehicle
                check_vehicle(params['rotorpy_plant'], params['fts_controller'].changed(
                    model_overrides(args.set), running=False))
        if args.restarts < 0 or args.domain is not None and not 0 <= args.domain <= 232:
            raise UsageError('--restarts must be >= 0 and --domain in 0 ... 232')
    except (UsageError, DftcError) as error:
        print(f'dftc_bringup: error: {error}', file=sys.stderr)
        return 2
    if args.domain is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    dds_environment()                     # the recorder's and the nodes' discovery profile
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    logs = Path(args.logs) if args.logs else Path(os.environ.get('TMPDIR', '/tmp')) / (
        f'dftc_bringup-{os.getpid()}')
    logs.mkdir(parents=True, exist_ok=True)
    live = LIVE_ROTORPY if rotorpy else LIVE
    specs = [(ns, node, node_arguments(node, params_file, ns, args.set, args.ros_arg, live))
             for ns in namespaces for node in nodes]
    supervisor = Supervisor(specs, logs, env, args.restarts, say)

    def request_stop(signum, frame):
        if supervisor.stop_requested:
            say('still stopping ...')
        supervisor.stop_requested = True
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, request_stop)
    recorder = None
    if args.record:
        try:
            recorder = start_recorder(Path(args.record), namespaces, say)
        except UsageError as error:
            print(f'dftc_bringup: error: {error}', file=sys.stderr)
            return 2
    try:
        code = supervisor.run()
    finally:
        if recorder is not None:
            recorder()
    say('stopped' if code == 0 else 'stopped after a failure')
    return code


def start_recorder(out: Path, namespaces: list[str], say):
    """Record the vehicles' topics into ``out/bag`` in a thread; returns the stop function."""
    import threading

    from dftc_ros.ros import qos
    from dftc_ros.sim.orchestrate import recorded_topics
    from dftc_ros.sim.recorder import BagRecorder, spin_recording
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    out.mkdir(parents=True, exist_ok=True)
    if (out / 'bag').exists():
        raise UsageError(f'{out / "bag"} exists: record into another folder')
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('dftc_bringup_recorder', context=context)
    topics = {t.name: t for ns in namespaces for t in recorded_topics(ns)}   # shared ones once
    recorder = BagRecorder(node, out / 'bag', list(topics.values()), lambda topic: qos.RECORDER)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()
    thread = threading.Thread(target=spin_recording, args=(executor, recorder, stop),
                              daemon=True)
    thread.start()
    say(f'recording {len(topics)} topics into {out / "bag"}')

    def finish():
        stop.set()
        thread.join(5.0)
        recorder.close()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        context.try_shutdown()
        say(f'bag closed: {sum(recorder.counts.values())} messages')
    return finish


if __name__ == '__main__':
    sys.exit(main())
