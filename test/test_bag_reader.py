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
dftc_sim's bag read back with Foxglove's MCAP reader, which we do not write it with.

One message per sample on odom and force_setpoint (the heartbeat and re-sends of a sample are
recorded once), the offered QoS of every topic and ``ros_distro: jazzy`` in metadata.yaml, so
``ros2 bag play`` restores the reliable 1000-deep control topics.
"""

from collections import Counter
import os
import subprocess
import sys

from conftest import CONFIG
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest
import yaml

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('bagread') / 'run'
    done = subprocess.run(
        [sys.executable, '-m', 'dftc_ros.sim.cli', '--params-file',
         os.path.join(CONFIG, 'paper_dt0p1.yaml'), '--t-final', '2', '--out', str(out),
         '--no-plots', '--quiet'], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return out / 'bag'


def test_foxglove_reads_one_message_per_sample(bag):
    counts, stamps = Counter(), {}
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=['/odom', '/force_setpoint', '/accel_setpoint']):
            counts[channel.topic] += 1
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            stamps.setdefault(channel.topic, []).append(stamp)
    samples = 21                                    # k = 0 ... 20 at Δt = 0.1 s to t = 2 s
    assert counts['/odom'] == samples and counts['/force_setpoint'] == samples, counts
    assert counts['/accel_setpoint'] == samples
    assert stamps['/odom'] == [k * 100_000_000 for k in range(samples)]


def test_metadata_holds_the_offered_qos_and_the_distro(bag):
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['ros_distro'] == 'jazzy'
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    for name in ('/odom', '/force_setpoint', '/reference', '/certificate'):
        qos = topics[name]['topic_metadata']['offered_qos_profiles']
        qos = yaml.safe_load(qos) if isinstance(qos, str) else qos
        assert qos and qos[0]['reliability'] == 'reliable' and qos[0]['depth'] == 1000, name
    clock = topics['/clock']['topic_metadata']['offered_qos_profiles']
    assert clock, 'the /clock QoS is recorded too'
    assert topics['/odom']['message_count'] == 21


def test_the_mcap_file_says_the_distro_of_metadata_yaml(bag):
    from test_bag_distro import distros
    assert distros(bag) == ('ros2', 'jazzy', 'jazzy')
