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
Shared fixtures: an isolated DDS domain, a test-side rclpy node, and node processes.

A test session keeps discovery on localhost and runs on the ROS_DOMAIN_ID you set; unset (or
empty), it picks a free one of its own, so parallel runs on one machine never see each other.
Node processes are real executables, started as ``ros2 run`` would; teardown stops them and
fails the test if one is left behind.

The ``fault_matrix`` fixture records rows of the fault matrix only when asked: with
``DFTC_FAULT_MATRIX`` naming a file, each row is appended to it as one JSON line.
``python bench/fault_matrix.py`` (``bash .ci/dev faults``) does that and writes the table
of docs/reliability.md; a test run itself writes no document.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time

from dftc_ros.sim.domain import free_domain_id
import pytest

# Before anything imports rclpy: the user's domain, else one of 10-99 that nobody on this
# machine uses now.
if not os.environ.get('ROS_DOMAIN_ID'):
    os.environ['ROS_DOMAIN_ID'] = str(free_domain_id())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# A run started in the background of a non-interactive shell (`bash .ci/run &` in a script)
# inherits SIGINT ignored, and so would every process a test starts: a Ctrl-C before a
# node's own first line (test_ros_plant's signal tests) would be lost. Give them a terminal's.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
# Fast DDS with the fast-discovery profile of config/ (docs/benchmarks.md, start-up).
os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', os.path.join(
    os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config',
    'fastdds_discovery.xml'))

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(REPO, 'config')


def stacks(pid: int) -> str:
    """Every thread's stack of process ``pid``, Python and native, by py-spy (.ci's set-up)."""
    spy = shutil.which('py-spy') or os.path.join(os.path.dirname(sys.executable), 'py-spy')
    if not os.access(spy, os.X_OK):
        return '(py-spy is not installed: no stacks)'
    try:
        done = subprocess.run([spy, 'dump', '--native', '--pid', str(pid)],
                              capture_output=True, text=True, timeout=30)
    except subprocess.TimeoutExpired:
        return '(py-spy dump timed out)'
    return (done.stdout + done.stderr)[-8000:]


def wait_until(predicate, timeout: float, what: str, poll: float = 0.02):
    """Poll ``predicate`` until it is true; fail naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(poll)
    pytest.fail(f'timed out after {timeout} s waiting for {what}')


class RosProbe:
    """A test-side node spinning in a thread, with helpers to collect messages."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('dftc_test_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        from dftc_ros.sim.orchestrate import spin_quietly
        self.thread = threading.Thread(target=spin_quietly, args=(self.executor,), daemon=True)
        self.thread.start()

    def collect(self, msg_type, topic: str, qos=None):
        """Subscribe ``topic``; return (subscription, list that fills with messages)."""
        from dftc_ros.ros import qos as profiles
        box = []

        def store(msg):
            with self.lock:
                box.append(msg)
        sub = self.node.create_subscription(msg_type, topic, store, qos or profiles.RECORDER)
        return sub, box

    def matched(self, *subscriptions, timeout: float = 20.0):
        """Wait until every subscription has a matched publisher (discovery is 0.2-2.6 s)."""
        wait_until(lambda: all(s.get_publisher_count() > 0 for s in subscriptions), timeout,
                   'matched publishers on ' + ', '.join(s.topic_name for s in subscriptions))

    def close(self):
        self.executor.shutdown(timeout_sec=1.0)
        self.thread.join(5.0)
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def probe():
    p = RosProbe()
    yield p
    p.close()


@pytest.fixture
def launch(tmp_path):
    """
    Start node processes by name and ROS arguments; all are stopped at teardown.

    ``launch(name, *ros_args)`` starts one and returns its ``NodeProcess``.
    """
    from dftc_ros.sim.orchestrate import NodeProcess, stop_all
    started = []

    def start(name, *args, log_name=None):
        log = tmp_path / f'{log_name or name}-{len(started)}.log'
        env = dict(os.environ, PYTHONUNBUFFERED='1')
        process = NodeProcess(name, ['--ros-args', *args], log, env)
        started.append(process)
        return process

    yield start
    stop_all(started)                  # together, as dftc_sim stops its nodes
    alive = [p.name for p in started if p.proc.poll() is None]
    assert not alive, f'processes left behind: {alive}'
    crashed = [p.log_path.name for p in started if 'Traceback' in p.log_path.read_text()]
    assert not crashed, f'a node printed a traceback: {crashed}'


# Where FaultMatrix rows go (JSON lines), fixed now in case a test changes directory.
FAULT_MATRIX = os.environ.get('DFTC_FAULT_MATRIX') or None
if FAULT_MATRIX:
    FAULT_MATRIX = os.path.abspath(FAULT_MATRIX)


class FaultMatrix:
    """
    Rows of the fault matrix: (category, fault, detected in [s] or None, outcome).

    Without ``DFTC_FAULT_MATRIX`` a row goes nowhere; with it, it is appended to that file as
    one JSON line, which ``bench/fault_matrix.py`` turns into the table of docs/reliability.md.
    """

    @classmethod
    def add(cls, category: str, fault: str, detected_in, outcome: str):
        if not FAULT_MATRIX:
            return
        row = {'category': category, 'fault': fault,
               'detected_in': None if detected_in is None else float(detected_in),
               'outcome': outcome}
        # one write of one line in append mode: rows of parallel workers do not interleave
        with open(FAULT_MATRIX, 'a', encoding='utf-8') as out:
            out.write(json.dumps(row, ensure_ascii=False) + '\n')


@pytest.fixture
def fault_matrix():
    return FaultMatrix
