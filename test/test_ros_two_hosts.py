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
One vehicle on two hosts: the plant and the controller in two network namespaces (issue 17 B).

The test builds two network namespaces joined by a veth pair (10.213.7.1/30 and .2, nothing
else is routed), runs ``lgvi_plant`` in one and ``fts_controller`` + ``trajectory_publisher``
in the other, discovering each other through ``ROS_STATIC_PEERS`` (the peer's address only),
with the UDPv4 transport only (two hosts share no memory), and checks that the lockstep
flight is the offline run of the same parameters, bit for bit. With
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` the static peer is the only way across (without
it the two sides never meet: tried by hand, the probe timed out hearing nothing); ``SUBNET``
is the default range, where multicast crosses the link as well. It needs root and
``ip netns``; it is skipped, saying which is missing, otherwise. The namespaces are deleted
whatever happens.
"""

import itertools
import json
import os
import shutil
import subprocess
import sys

from conftest import CONFIG, wait_until
from dftc_ros.config import load_params, scenario_of, with_overrides
from dftc_ros.core.simulate import run_scenario
from dftc_ros.core.timing import dt_nanoseconds, sample_stamp
from dftc_ros.sim.orchestrate import die_with_parent, node_command, NodeProcess, stop_all
import numpy as np
import pytest

pytestmark = pytest.mark.ros

PAPER = os.path.join(CONFIG, 'paper_dt0p01.yaml')
T_FINAL = 0.5  # s: 50 steps of 0.01 s
PLANT_ADDRESS, CONTROLLER_ADDRESS = '10.213.7.1', '10.213.7.2'  # a private /30 of their own
TIMEOUT = 30.0  # s for the probe: discovery, then the 50 steps

# Runs in the controller's namespace: waits until it hears the plant's sample 0 and the
# controller's answer to it, starts the plant, and writes the odometry and forces it heard
# (stamp in ns: value) as JSON. Exit 1 with what it was waiting for on a timeout.
PROBE = r"""
import json, sys, time
import rclpy
from dftc_ros.ros import conversions as cv, qos
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from std_srvs.srv import Trigger

out, last_ns, timeout = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
rclpy.init()
node = rclpy.create_node('dftc_two_hosts_probe')
odoms, forces = {}, {}
node.create_subscription(Odometry, '/odom', lambda m: odoms.setdefault(
    cv.from_time(m.header.stamp), cv.odometry_to_state(m).position.tolist()), qos.RECORDER)
node.create_subscription(WrenchStamped, '/force_setpoint', lambda m: forces.setdefault(
    cv.from_time(m.header.stamp), [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]),
    qos.RECORDER)
start = node.create_client(Trigger, '/lgvi_plant/start')
began = time.monotonic()


def spin_until(done, what):
    while not done():
        if time.monotonic() - began > timeout:
            print(f'probe: timed out after {timeout} s waiting for {what} (odometry '
                  f'{sorted(odoms)[-3:]}, forces {sorted(forces)[-3:]})', flush=True)
            sys.exit(1)
        rclpy.spin_once(node, timeout_sec=0.05)


spin_until(lambda: 0 in odoms and 0 in forces and start.service_is_ready(),
           'sample 0 of the plant, the answer of the controller and ~/start')
print(f'probe: discovered the loop after {time.monotonic() - began:.2f} s', flush=True)
future = start.call_async(Trigger.Request())
spin_until(future.done, 'the answer of ~/start')
assert future.result().success, future.result().message
spin_until(lambda: last_ns in odoms and last_ns in forces, 'the last sample')
with open(out, 'w') as f:
    json.dump({'odom': odoms, 'force': forces}, f)
node.destroy_node()
rclpy.try_shutdown()
"""


class NamespacedProcess(NodeProcess):
    """A command in a network namespace (``ip netns exec``), in its own process group."""

    def __init__(self, netns: str, name: str, command: list[str], log_path, env: dict):
        self.name = name
        self.log_path = log_path
        self.log = open(log_path, 'wb')
        self.proc = subprocess.Popen(['ip', 'netns', 'exec', netns, *command], stdout=self.log,
                                     stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     env=env, start_new_session=True,
                                     preexec_fn=die_with_parent())


def ip(*args) -> None:
    """Run ``ip ARGS``; fail the test with its message if it fails."""
    done = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=10)
    if done.returncode != 0:
        pytest.fail(f'ip {" ".join(args)}: {done.stderr.strip()}')


RUNS = itertools.count()  # namespace names of this process's runs: pid and run number


@pytest.fixture
def two_hosts():
    """Two network namespaces joined by a veth pair: plant's, controller's, controller's link."""
    if os.geteuid() != 0:
        pytest.skip('needs root to create network namespaces')
    if shutil.which('ip') is None:
        pytest.skip('needs the ip command (iproute2) for network namespaces')
    tag = f'{os.getpid()}-{next(RUNS)}'
    plant, controller = f'dftc-{tag}-plant', f'dftc-{tag}-ctrl'
    links = f'dftc{tag}p', f'dftc{tag}c'  # at most 15 characters
    created = []
    try:
        tried = subprocess.run(['ip', 'netns', 'add', plant], capture_output=True, text=True,
                               timeout=10)
        if tried.returncode != 0:
            pytest.skip(f'ip netns is not available here: {tried.stderr.strip()}')
        created.append(plant)
        ip('netns', 'add', controller)
        created.append(controller)
        ip('link', 'add', links[0], 'netns', plant, 'type', 'veth',
           'peer', 'name', links[1], 'netns', controller)
        for netns, device, address in ((plant, links[0], PLANT_ADDRESS),
                                       (controller, links[1], CONTROLLER_ADDRESS)):
            ip('-n', netns, 'addr', 'add', f'{address}/30', 'dev', device)
            ip('-n', netns, 'link', 'set', device, 'up')
            ip('-n', netns, 'link', 'set', 'lo', 'up')
        # the link carries traffic (both ends UP) before a participant starts: one started
        # on a link not yet up heard nothing for 30 s in a fresh-clone run
        wait_until(lambda: all(link_state(netns, device) == 'UP' for netns, device in
                               ((plant, links[0]), (controller, links[1]))), 10,
                   'the veth pair to come up')
        yield plant, controller, links[1]
    finally:
        for netns in created:  # deletes the veth pair with them
            subprocess.run(['ip', 'netns', 'delete', netns], capture_output=True, timeout=10)
        left = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
        assert not any(netns in left for netns in created), left


def host_environment(discovery_range: str, peer: str) -> dict:
    """Return the environment of a node on one host: discovery range, the peer's address."""
    return dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_COLORIZED_OUTPUT='0',
                ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range, ROS_STATIC_PEERS=peer,
                FASTDDS_BUILTIN_TRANSPORTS='UDPv4')  # no shared memory between two hosts


def link_state(netns: str, device: str) -> str:
    """Return the operational state of ``device`` in ``netns`` (UP once it carries traffic)."""
    shown = subprocess.run(['ip', '-n', netns, '-j', 'link', 'show', 'dev', device],
                           check=True, capture_output=True, text=True, timeout=10).stdout
    return json.loads(shown)[0].get('operstate', '')


def received_packets(netns: str, device: str) -> int:
    """Packets ``device`` in ``netns`` has received since it was created."""
    shown = subprocess.run(['ip', '-n', netns, '-j', '-s', 'link', 'show', 'dev', device],
                           check=True, capture_output=True, text=True, timeout=10).stdout
    return json.loads(shown)[0]['stats64']['rx']['packets']


@pytest.mark.parametrize('discovery_range', ['LOCALHOST', 'SUBNET'])
def test_plant_and_controller_on_two_hosts_fly_the_offline_run(
        two_hosts, tmp_path, discovery_range):
    plant_ns, controller_ns, controller_link = two_hosts
    params = with_overrides(load_params(PAPER), {'t_final': T_FINAL})
    dt_ns = dt_nanoseconds(params['lgvi_plant'].dt)
    steps = round(T_FINAL / params['lgvi_plant'].dt)
    last_ns = sample_stamp(steps, dt_ns)
    plant_env = host_environment(discovery_range, CONTROLLER_ADDRESS)
    controller_env = host_environment(discovery_range, PLANT_ADDRESS)
    out = tmp_path / 'heard.json'
    processes = []

    def start(netns, name, command, env):
        processes.append(NamespacedProcess(netns, name, command, tmp_path / f'{name}.log', env))
        return processes[-1]

    try:
        args = ['--ros-args', '--params-file', PAPER]
        start(plant_ns, 'lgvi_plant', node_command('lgvi_plant') + args
              + ['-p', f't_final:={T_FINAL}', '-p', 'autostart:=false'], plant_env)
        for name in ('fts_controller', 'trajectory_publisher'):
            start(controller_ns, name, node_command(name) + args, controller_env)
        probe = start(controller_ns, 'probe',
                      [sys.executable, '-c', PROBE, str(out), str(last_ns), str(TIMEOUT)],
                      controller_env)
        try:
            probe.proc.wait(TIMEOUT + 10)
        except subprocess.TimeoutExpired:
            pass
        logs = '\n'.join(f'{p.name}:\n{p.tail()}' for p in processes)
        assert probe.proc.returncode == 0, logs
        for process in processes[:-1]:
            assert process.exited() is None, f'{process.name} exited early:\n{logs}'
        # the plant's odometry came over the link (one UDP datagram or more a sample)
        assert received_packets(controller_ns, controller_link) > steps
    finally:
        stop_all(processes)
    assert not [p.name for p in processes if p.proc.poll() is None]
    assert not [p.name for p in processes if 'Traceback' in p.log_path.read_text()]
    heard = json.loads(out.read_text())
    odom = {int(k): v for k, v in heard['odom'].items()}
    force = {int(k): v for k, v in heard['force'].items()}
    stamps = [sample_stamp(k, dt_ns) for k in range(steps + 1)]
    assert sorted(odom) == sorted(force) == stamps  # every step (heard from sample 0 on)
    ref = run_scenario(scenario_of(params))
    assert ref.position.shape == (steps + 1, 3)
    # lockstep is deterministic: the flight over the link is the offline one, bit for bit
    np.testing.assert_array_equal(np.array([odom[s] for s in stamps]), ref.position)
    np.testing.assert_array_equal(np.array([force[s] for s in stamps]), ref.force)
