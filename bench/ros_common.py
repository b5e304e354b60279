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
What the ROS benchmarks share: an isolated DDS environment, child processes, CPU time.

Every rclpy part of a ROS benchmark runs in a child process started here with its own
environment: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, a ``ROS_DOMAIN_ID`` drawn at random
in 10 ... 99 for each measurement among those no participant uses now
(:func:`dftc_ros.sim.domain.free_domain_id`), and ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` (the
transport of ``dftc_sim`` runs) unless the Fast DDS defaults are asked for. The benchmark
process itself never initialises rclpy, so one measurement cannot inherit another's domain or
transport. A run that starts elsewhere after the draw can still meet ours on one domain:
where the benchmark starts the nodes itself it also puts them in a namespace of their own
(:func:`unique_namespace`), so no topic of another run reaches them.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import secrets
import signal
import subprocess
import sys
import tempfile
import time

from dftc_ros.sim.domain import free_domain_id

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
VENV = Path(sys.prefix)
#: Transport of dftc_sim runs (dftc_ros.sim.orchestrate.TRANSPORT); None = Fast DDS defaults.
UDP = 'UDPv4'
CLOCK_TICKS = os.sysconf('SC_CLK_TCK')
STOP_GRACE = (4.0, 2.0)  # s after SIGINT, then after SIGTERM, before SIGKILL


def isolated_env(transport: str | None = UDP) -> dict:
    """
    os.environ on a fresh random domain, localhost discovery, the given Fast DDS transport.

    ``transport`` None removes ``FASTDDS_BUILTIN_TRANSPORTS`` (Fast DDS defaults). Either way
    rmw_fastrtps puts its own shared memory + UDPv4 transports in place of the built-in ones
    for the LOCALHOST range (see :func:`shm_transport`), so data between the processes goes
    through shared memory. The Fast DDS discovery profile that dftc_sim uses is set too.
    """
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=str(free_domain_id()),
               PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0', MPLBACKEND='Agg')
    env.pop('ROS_LOCALHOST_ONLY', None)
    if transport is None:
        env.pop('FASTDDS_BUILTIN_TRANSPORTS', None)
    else:
        env['FASTDDS_BUILTIN_TRANSPORTS'] = transport
    # the discovery profile dftc_sim gives its nodes (dftc_ros.sim.orchestrate), if any
    profile = ROOT / 'config' / 'fastdds_discovery.xml'
    if 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env and profile.exists():
        env['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(profile)
    # setup.cfg puts the node executables where `ros2 run` looks: <prefix>/lib/dftc_ros
    path = [str(VENV / 'lib' / 'dftc_ros'), str(VENV / 'bin'), env.get('PATH', '')]
    env['PATH'] = os.pathsep.join(path)
    return env


def unique_namespace() -> str:
    """Return a ROS namespace no other run uses, e.g. ``/bench_3fa9c2d1``."""
    return f'/bench_{secrets.token_hex(4)}'


def shm_transport(pid: int | str = 'self') -> bool:
    """
    Tell whether the process maps Fast DDS shared-memory segments: its SHM transport is on.

    Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps replaces Fast DDS's
    built-in transports by its own shared memory + UDPv4 pair, so ``FASTDDS_BUILTIN_TRANSPORTS``
    is ignored and processes of one host exchange data through shared memory; this tells
    which transport a measurement really used.
    """
    try:
        with open(f'/proc/{pid}/maps') as maps:
            return any('/dev/shm/fastrtps_' in line for line in maps)
    except OSError:
        return False


def cpu_seconds(pid: int) -> float:
    """User + system CPU time (s) of process ``pid`` so far, from /proc/<pid>/stat."""
    stat = Path(f'/proc/{pid}/stat').read_text()
    fields = stat[stat.rindex(')') + 2:].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime, stime


def machine_ticks() -> tuple[float, float]:
    """(busy, total) CPU seconds of the whole machine so far, summed over cores (/proc/stat)."""
    with open('/proc/stat') as stat:
        fields = [int(x) for x in stat.readline().split()[1:9]]
    idle = fields[3] + fields[4]  # idle, iowait
    total = sum(fields)
    return (total - idle) / CLOCK_TICKS, total / CLOCK_TICKS


def busy_cores(start: tuple[float, float], end: tuple[float, float]) -> float:
    """Cores busy on average between two ``machine_ticks()``, by every process (ours too)."""
    busy, total = end[0] - start[0], end[1] - start[1]
    return (os.cpu_count() or 1) * busy / total if total > 0 else float('nan')


class Child:
    """A child process in its own session, stdout captured to a file, stopped on ``stop``."""

    def __init__(self, argv: list[str], env: dict, log: Path):
        self.argv = argv
        self.log_path = log
        self.log = open(log, 'wb')
        self.proc = subprocess.Popen(argv, stdout=self.log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=env, cwd=ROOT,
                                     start_new_session=True)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def text(self) -> str:
        if not self.log.closed:
            self.log.flush()
        return self.log_path.read_text(errors='replace')

    def tail(self, lines: int = 12) -> str:
        return '\n'.join('    ' + line for line in self.text().strip().splitlines()[-lines:])

    def wait(self, timeout: float) -> int:
        """Exit code; on time-out stop the child and raise RuntimeError with its log."""
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.stop()
            raise RuntimeError(f'{" ".join(self.argv)} did not finish within {timeout:g} s:\n'
                               f'{self.tail()}') from None

    def stop(self) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL to the child's process group."""
        for sig, grace in ((signal.SIGINT, STOP_GRACE[0]), (signal.SIGTERM, STOP_GRACE[1]),
                           (signal.SIGKILL, 5.0)):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(grace)
            except subprocess.TimeoutExpired:
                continue
        if not self.log.closed:
            self.log.close()
        return self.proc.poll()


def last_json(child: Child) -> dict:
    """Return the last line of the child's output that is a JSON object (its result)."""
    for line in reversed(child.text().splitlines()):
        line = line.strip()
        if line.startswith('{'):
            try:
                return json.loads(line)
            except ValueError:
                continue
    raise RuntimeError(f'{" ".join(child.argv)} printed no result:\n{child.tail()}')


def probe_run(target: list[str], probe: list[str], name: str, timeout: float,
              prefix: str) -> dict:
    """
    Run ``probe`` against ``target`` on a fresh domain and namespace; return its result.

    ``target`` and ``probe`` are argv lists in which ``{namespace}`` and (probe only)
    ``{pid}``, the target's process id, are filled in. The result is the probe's last JSON
    line, with the domain and namespace; ``name`` names the target in errors.
    """
    env = isolated_env(UDP)
    namespace = unique_namespace()
    children = []
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        try:
            node = Child([a.format(namespace=namespace) for a in target], env,
                         Path(tmp) / 'target.log')
            children.append(node)
            child = Child([a.format(namespace=namespace, pid=node.pid) for a in probe], env,
                          Path(tmp) / 'probe.log')
            children.append(child)
            code = child.wait(timeout)
            if code != 0:
                raise RuntimeError(f'the probe exited with {code}:\n{child.tail()}\n'
                                   f'{name}:\n{node.tail()}')
            if node.proc.poll() is not None:
                raise RuntimeError(f'{name} exited during the run:\n{node.tail()}')
            result = last_json(child)
        finally:
            stop_all(children)
    result.update(domain_id=int(env['ROS_DOMAIN_ID']), namespace=namespace)
    return result


def quoted(argv: list[str]) -> str:
    """Return ``argv`` as a command line with paths relative to the repository."""
    return ' '.join(argv[:1] + [a.replace(str(ROOT) + '/', '') for a in argv[1:]])


def stop_all(children) -> None:
    """Stop every child, the last started first."""
    for child in reversed(list(children)):
        child.stop()


def wall_ns() -> int:
    """Wall-clock ns, the clock of rosbag2 receive stamps (time.time_ns)."""
    return time.time_ns()
