"""Shared fixtures: an isolated DDS domain, a test-side rclpy node, and node processes.

Every test session picks its own ROS_DOMAIN_ID and keeps discovery on localhost, so parallel
runs on one machine never see each other. Node processes are real executables, started as
``ros2 run`` would; teardown stops them and fails the test if one is left behind.
"""

from __future__ import annotations

import os
import threading
import time

import pytest

from dftc_ros.sim.domain import free_domain_id

# Before anything imports rclpy: a domain of 10-99 that nobody on this machine uses now.
os.environ['ROS_DOMAIN_ID'] = str(free_domain_id())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
# Fast DDS with the fast-discovery profile of config/ (docs/benchmarks.md, start-up).
os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', os.path.join(
    os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'config',
    'fastdds_discovery.xml'))

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CONFIG = os.path.join(REPO, 'config')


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
    """``launch(name, *ros_args)`` starts a node process; all are stopped at teardown."""
    from dftc_ros.sim.orchestrate import NodeProcess
    started = []

    def start(name, *args, log_name=None):
        log = tmp_path / f'{log_name or name}-{len(started)}.log'
        env = dict(os.environ, PYTHONUNBUFFERED='1')
        process = NodeProcess(name, ['--ros-args', *args], log, env)
        started.append(process)
        return process

    yield start
    for process in started:
        process.stop()
    alive = [p.name for p in started if p.proc.poll() is None]
    assert not alive, f'processes left behind: {alive}'
    crashed = [p.log_path.name for p in started if 'Traceback' in p.log_path.read_text()]
    assert not crashed, f'a node printed a traceback: {crashed}'


class FaultMatrix:
    """Rows of the fault matrix (fault -> detected in, outcome), written to
    docs/reliability.md at the end of a session that ran the fault tests."""

    rows: list = []

    @classmethod
    def add(cls, category: str, fault: str, detected_in, outcome: str):
        cls.rows.append((category, fault, detected_in, outcome))


@pytest.fixture
def fault_matrix():
    return FaultMatrix


def pytest_sessionfinish(session, exitstatus):
    # only a run of the whole suite rewrites the document, never a subset (a run of
    # test_ros_fault_matrix.py alone has only the rows of that file)
    options = session.config.option
    whole = (not options.keyword and not options.markexpr
             and [os.path.realpath(os.path.join(session.config.invocation_params.dir, a))
                  for a in session.config.args] == [os.path.realpath(os.path.join(REPO, 'test'))])
    if not whole or len(FaultMatrix.rows) < 20 or os.environ.get('DFTC_NO_MATRIX'):
        return
    import platform
    import sys
    path = os.path.join(REPO, 'docs', 'reliability.md')
    marker = '<!-- fault-matrix: generated by the test run -->'
    try:
        text = open(path).read()
        head = text.split(marker)[0]
    except FileNotFoundError:
        head = '# Reliability\n\n'
    lines = [marker, '',
             f'Written by `{" ".join(["pytest"] + sys.argv[1:])}` on {platform.node()} '
             f'(Python {platform.python_version()}), exit status {int(exitstatus)}. '
             'Each row is one fault a test injected into real node processes over an isolated '
             'DDS domain; "detected in" is the wall time from the injection to the '
             'diagnostic, log line or exit that reports it.', '',
             '| category | fault | detected in | outcome |', '|---|---|---|---|']
    for category, fault, detected_in, outcome in FaultMatrix.rows:
        shown = '-' if detected_in is None else f'{detected_in * 1e3:.0f} ms'
        lines.append(f'| {category} | {fault} | {shown} | {outcome} |')
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, 'w') as out:
        out.write(head + '\n'.join(lines) + '\n')
