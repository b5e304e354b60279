"""Shared fixtures: an isolated DDS domain, a test-side rclpy node, and node processes.

Every test session picks its own ROS_DOMAIN_ID and keeps discovery on localhost, so parallel
runs on one machine never see each other. Node processes are real executables, started as
``ros2 run`` would; teardown stops them and fails the test if one is left behind.
"""

from __future__ import annotations

import os
import random
import threading
import time

import pytest

# Before anything imports rclpy: 0-101 are the safe domain ids on Linux.
os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randrange(10, 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')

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
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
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
