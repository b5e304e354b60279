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
ROS closed loop: dftc_sim steps/s against the ping-pong ceiling, start-up, Table I end to end.

Loop: ``dftc_sim --params-file paper_dt0p01.yaml --t-final 30 --no-plots --quiet`` (three node
processes and the recorder, lockstep, a fresh random domain, the DDS environment of
bench/ros_common.py), 3000 steps. The rate is read from the bag dftc_sim writes: rosbag2
receive stamps (the recorder's ``time.time_ns()``) of the first ``/force_setpoint`` stamped
t_1 and the first stamped t_N, (N - 1) steps between them; forces stamped t_0 are left out
because the loop also answers the heartbeat sample 0 before ``~/start``. Ceiling: the
ping-pong of bench/ros_pingpong.py (5000 round trips) in the same DDS environment, run
alternately with the loop, medians of 3 of both; the ratio ours/ceiling is target 3 (≥ 0.8).
A second baseline, for information, is the same ping-pong with a third process recording
both topics as dftc_sim's recorder does: dftc_sim records five topics of the loop, and on
two cores that alone takes a large part of the bare ping-pong's rate.
Start-up: from launching ``dftc_sim`` to the first step, the receive stamp of the first
``/odom`` stamped t_1 (the plant stepped once); its baseline is the ping-pong's launch → first
answer, the floor of a two-process rclpy start-up here. Table I: ``dftc_sim --table1
--no-plots --quiet`` wall time from launch to exit, split by its six bags; baseline the same
six cases with ``--offline`` (core only, no ROS).

Limits: target 3 (0.8 of the bare ping-pong) is not reached, and cannot be with a recorded
run on this two-core machine: the ping-pong alone, recorded by dftc_sim's recorder (two
topics), runs at 0.7-0.8 of the bare one (``ros_loop_vs_recorded_pingpong``), and dftc_sim
records five (odom, force_setpoint, certificate, /clock, reference), in four Python
processes. What a step costs (py-spy, perf, in-process timing): each rclpy wake-up 120-190 µs
of CPU (rebuilding the wait set in Python, about half, and rmw_fastrtps's wait with a futex
sleep, the other half), each delivery to a reader the writer's and the reader's Fast DDS
work; the controller's own work per sample was about 50 µs before the redesign of issue 9
and is 150-200 µs since (the law in numpy over (..., 3) arrays, about 40 µs instead of 1.5;
its checks and monitor; a third publication, accel_setpoint), which took the loop from
~1040 to ~680 steps/s (on the Intel machine of the earlier figures). On 2026-12-22, on this
AMD machine, the law's component-first arithmetic, one vehicle's limits in floats and a
reference window checked as three columns took the controller's in-process work per sample
(decode to answer, config/enu_helix.yaml at 1 kHz, timed by hand, no bench row) from ~400
to ~235 µs and this loop from 534 steps/s (0.40 of the ping-pong, the law change alone,
one run of this bench) to 600 (0.45, the row above); issue 16 asks for
0.5. py-spy of that loop: the controller and the plant each spend about a fifth of their
wall time in ``Publisher.publish`` (on two cores beside two other busy processes: mostly
waiting for a core), and the rest in rclpy's executor. Done: /clock every 10th step, CDR
decoding by rosbags instead of rclpy's message objects, a recorder that drains every 5 ms,
no timeout timer per wait, gc.freeze(): 583 -> ~1040 steps/s (0.28 -> 0.51) before the
redesign. Not done: a wait set
kept between waits (rclpy has no public API for it; about 10 % by the figures above), a
best-effort recorder (risks a lost sample).

Run alone: ``python bench/ros_loop.py [--quick]`` prints the figures as JSON; ``--one`` one
loop run, ``--table1`` one Table I run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

from common import Figure
from ros_common import (
    busy_cores,
    Child,
    isolated_env,
    machine_ticks,
    ROOT,
    shm_transport,
    UDP,
    wall_ns,
)
import ros_pingpong

NAME = 'ros_loop'
TITLE = ('ROS closed loop: dftc_sim steps/s against the two-process ping-pong ceiling, '
         'start-up, Table I end to end')
COMMAND = 'bash .ci/dev bench --only ros_loop'
DT = 0.01
T_FINAL = 30.0
RUN_TIMEOUT = 180.0  # s, one dftc_sim invocation


def loop_command(out: Path, t_final: float = T_FINAL) -> list[str]:
    return ['dftc_sim', '--params-file', 'paper_dt0p01.yaml', '--t-final', f'{t_final:g}',
            '--no-plots', '--quiet', '--out', str(out)]


def bag_times(bag: Path, dt: float = DT) -> dict:
    """
    Receive stamps (ns) from the bag, read without deserialising (stamps from the CDR header).

    ``by_k[(topic, k)]``: first reception of /odom and /force_setpoint stamped t_k;
    ``first[topic]``: first reception on each topic; ``foreign``: messages of those two topics
    whose bytes differ from the first one with the same stamp (the loop re-sends only identical
    samples, so these came from another run that drew the same domain).
    """
    from dftc_ros.sim.recorder import header_stamp_ns
    from rosbags.rosbag2 import Reader
    dt_ns = round(dt * 1e9)
    first, by_k, payload, foreign = {}, {}, {}, 0
    with Reader(bag) as reader:
        for connection, received, raw in reader.messages():
            topic = connection.topic
            first.setdefault(topic, received)
            if topic in ('/odom', '/force_setpoint'):
                key = (topic, round(header_stamp_ns(raw) / dt_ns))
                by_k.setdefault(key, received)
                foreign += bytes(payload.setdefault(key, bytes(raw))) != bytes(raw)
    return {'first': first, 'by_k': by_k, 'foreign': foreign}


def loop_run(t_final: float = T_FINAL) -> dict:
    """One dftc_sim run: steps/s from the bag, start-up, wall time of the command."""
    steps = round(t_final / DT)
    env = isolated_env(UDP)
    with tempfile.TemporaryDirectory(prefix='dftc_loop_') as tmp:
        out = Path(tmp) / 'run'
        ticks, children_cpu = machine_ticks(), _children_cpu()
        launch = wall_ns()
        start = time.perf_counter()
        child = Child(loop_command(out, t_final), env, Path(tmp) / 'dftc_sim.log')
        try:
            shm = _transport_of(child)
            code = child.wait(RUN_TIMEOUT)
        finally:
            child.stop()
        wall = time.perf_counter() - start
        ended = wall_ns()
        busy = busy_cores(ticks, machine_ticks())
        ours = (_children_cpu() - children_cpu) / wall
        if code != 0:
            raise RuntimeError(f'dftc_sim exited with {code}:\n{child.tail()}')
        times = bag_times(out / 'bag')
    if times['foreign']:
        raise ForeignMessagesError(f'{times["foreign"]} messages of another run on domain '
                                   f'{env["ROS_DOMAIN_ID"]}')
    by_k = times['by_k']
    t1, tn = by_k[('/force_setpoint', 1)], by_k[('/force_setpoint', steps)]
    return {'steps': steps, 'steps_per_s': (steps - 1) / ((tn - t1) * 1e-9),
            'loop_s': (tn - t1) * 1e-9,
            'startup_first_step_s': (by_k[('/odom', 1)] - launch) * 1e-9,
            'startup_first_odom_s': (times['first']['/odom'] - launch) * 1e-9,
            'command_s': wall, 'exit_after_last_step_s': (ended - tn) * 1e-9,
            'cpu_cores': ours, 'shm_transport': shm, 'others_busy_cores': busy - ours,
            'domain_id': int(env['ROS_DOMAIN_ID'])}


def _transport_of(child: Child, timeout: float = 20.0) -> bool | None:
    """Whether dftc_sim's recorder took the shared-memory transport, once it is up."""
    deadline = time.monotonic() + timeout
    while child.proc.poll() is None and time.monotonic() < deadline:
        if shm_transport(child.pid):
            return True
        time.sleep(0.1)
    return None if child.proc.poll() is not None else False


def _children_cpu() -> float:
    """CPU seconds of every waited-for child process and its waited-for descendants."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


class ForeignMessagesError(RuntimeError):
    """The bag holds messages of another run that drew the same ROS_DOMAIN_ID."""


def loop_run_clean(attempts: int = 3) -> dict:
    """:func:`loop_run` again (on another random domain) while another run's messages got in."""
    for attempt in range(1, attempts + 1):
        try:
            return dict(loop_run(), attempts=attempt)
        except ForeignMessagesError:
            if attempt == attempts:
                raise
    raise AssertionError('unreachable')


def table1_run(offline: bool = False) -> dict:
    """
    ``dftc_sim --table1 --no-plots --quiet`` (or ``--offline``): wall time from launch to exit.

    Over ROS the six bags also split the time, run by run in the order they ran:
    ``between_s`` from launch or the previous run's last force to this run's first /odom
    (stopping the nodes, reading the bag, writing the outputs, starting the next nodes, the
    recorder discovering the plant), ``to_first_step_s`` from there to the first step (the
    recorder waiting to hear every loop topic before ``~/start``), ``loops_s`` from the first
    step to the last force, ``tail_s`` from the last force to the exit.
    """
    argv = ['dftc_sim', '--table1', '--no-plots', '--quiet'] + (['--offline'] if offline else [])
    env = isolated_env(UDP)
    with tempfile.TemporaryDirectory(prefix='dftc_table1_') as tmp:
        out = Path(tmp) / 'out'
        launch = wall_ns()
        start = time.perf_counter()
        child = Child(argv + ['--out', str(out)], env, Path(tmp) / 'log')
        try:
            code = child.wait(RUN_TIMEOUT)
        finally:
            child.stop()
        seconds = time.perf_counter() - start
        ended = wall_ns()
        if code != 0:
            raise RuntimeError(f'{" ".join(argv)} exited with {code}:\n{child.tail()}')
        result = {'seconds': seconds, 'command': ' '.join(argv) + ' --out <tmp>'}
        if offline:
            return result
        spans, previous = [], launch
        for case in sorted(out.glob('*/bag'), key=lambda bag: bag.stat().st_mtime):
            match = re.search(r'_dt([0-9.]+)_tf([0-9.]+)$', case.parent.name)
            dt, t_final = float(match[1]), float(match[2])
            times = bag_times(case, dt)
            by_k, first = times['by_k'], times['first']['/odom']
            step1, last = by_k[('/odom', 1)], by_k[('/force_setpoint', round(t_final / dt))]
            spans.append(((first - previous) * 1e-9, (step1 - first) * 1e-9,
                          (last - step1) * 1e-9))
            previous = last
    result.update(runs=len(spans), between_s=[round(span[0], 2) for span in spans],
                  to_first_step_s=[round(span[1], 2) for span in spans],
                  loops_s=[round(span[2], 2) for span in spans],
                  tail_s=round((ended - previous) * 1e-9, 2))
    return result


def source_state() -> str:
    """Return the commit measured, with ``-dirty`` if the working tree had changes."""
    try:
        return subprocess.run(['git', 'describe', '--always', '--dirty'], cwd=ROOT,
                              capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return 'unknown'


def run(quick: bool = False) -> list[Figure]:
    repeats, trips = (1, 2000) if quick else (3, 5000)
    loops, ceilings, recorded = [], [], []
    for _ in range(repeats):  # alternate, so a slow phase of the machine hits all three
        ceilings.append(ros_pingpong.measure(round_trips=trips, transport=UDP))
        loops.append(loop_run_clean())
        recorded.append(ros_pingpong.measure(round_trips=trips, transport=UDP, recorded=True))
    table1, offline = table1_run(), table1_run(offline=True)
    rate = statistics.median(r['steps_per_s'] for r in loops)
    ceiling = statistics.median(r['round_trips_per_s'] for r in ceilings)
    recorded_ceiling = statistics.median(r['round_trips_per_s'] for r in recorded)
    startup = statistics.median(r['startup_first_step_s'] for r in loops)
    floor = statistics.median(r['startup_s'] for r in ceilings)
    source = source_state()
    loop_cmd = ' '.join(loop_command(Path('<tmp>')))
    return [
        Figure('ros_loop_steps_per_s', rate, ceiling, 'steps/s', 'higher',
               f'dftc_sim lockstep closed loop, {loops[0]["steps"]} steps at Δt = {DT:g} s, '
               f'median of {repeats}',
               f'two-process rclpy ping-pong in the same DDS environment, {trips} round trips, '
               f'median of {repeats} alternated with ours', 'ratio ≥ 0.8 (80 % of the ceiling)',
               COMMAND,
               {'loop_command': loop_cmd, 'loop_rates_per_s': [round(r['steps_per_s'])
                                                               for r in loops],
                'ceiling_rates_per_s': [round(r['round_trips_per_s']) for r in ceilings],
                'ceiling_rtt_p50_us': statistics.median(r['rtt_p50_us'] for r in ceilings),
                'loop_step_mean_us': 1e6 / rate, 'source': source,
                'shm_transport': sorted({str(r['shm_transport']) for r in loops}
                                        | {str(r['shm_transport']) for r in ceilings}),
                'others_busy_cores': [round(r['others_busy_cores'], 2) for r in loops],
                'attempts': [r['attempts'] for r in loops]}),
        Figure('ros_loop_vs_recorded_pingpong', rate, recorded_ceiling, 'steps/s', 'higher',
               'the same dftc_sim runs as ros_loop_steps_per_s',
               "the ping-pong with a third process recording both topics with dftc_sim's "
               f'recorder (raw, drained every 5 ms), {trips} round trips, median of {repeats} '
               'alternated with ours: what recording alone costs the ceiling', '', COMMAND,
               {'loop_rates_per_s': [round(r['steps_per_s']) for r in loops],
                'recorded_ceiling_rates_per_s': [round(r['round_trips_per_s'])
                                                 for r in recorded],
                'plain_ceiling_per_s': round(ceiling), 'source': source}),
        Figure('ros_startup_first_step', startup, floor, 's', 'lower',
               'dftc_sim: launch to the first step (first /odom stamped t_1 in the bag), '
               f'median of {repeats}',
               'ping-pong: launch of two bare rclpy processes to the first answer',
               '≤ 3 s', COMMAND,
               {'loop_command': loop_cmd,
                'first_step_s': [round(r['startup_first_step_s'], 3) for r in loops],
                'first_odom_s': [round(r['startup_first_odom_s'], 3) for r in loops],
                'command_s': [round(r['command_s'], 2) for r in loops],
                'exit_after_last_step_s': [round(r['exit_after_last_step_s'], 2)
                                           for r in loops],
                'pingpong_startup_s': [round(r['startup_s'], 3) for r in ceilings],
                'source': source}),
        Figure('ros_table1_end_to_end', table1['seconds'], offline['seconds'], 's', 'lower',
               'dftc_sim --table1 --no-plots --quiet: launch to exit, six runs over ROS 2',
               'dftc_sim --offline --table1 --no-plots --quiet (the same six cases, core only)',
               '≤ 15 s', COMMAND,
               {'command': table1['command'], 'ros_steps': 2 * (500 + 200 + 300),
                'runs': table1['runs'], 'between_runs_s': table1['between_s'],
                'to_first_step_s': table1['to_first_step_s'], 'loops_s': table1['loops_s'],
                'tail_s': table1['tail_s'],
                'source': source}),
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='one repeat, shorter ping-pong')
    ap.add_argument('--one', action='store_true', help='one dftc_sim run only, as JSON')
    ap.add_argument('--table1', action='store_true', help='one --table1 run only, as JSON')
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(loop_run_clean(), indent=2))
        return 0
    if args.table1:
        print(json.dumps(table1_run(), indent=2))
        return 0
    print(json.dumps([f.as_json() for f in run(args.quick)], indent=2, ensure_ascii=False))
    return 0


if __name__ == '__main__':
    sys.exit(main())
