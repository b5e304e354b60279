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

"""A bag says one ros_distro, jazzy, in metadata.yaml and in its MCAP (Foxglove's reader)."""

from dftc_ros.ros import wire
from dftc_ros.sim.recorder import BagWriter, recover_bag, ROS_DISTRO
from mcap.reader import make_reader
import pytest
import yaml


def distros(bag) -> tuple[str, str, str]:
    """Return the MCAP header's profile, its rosbag2 record's ros_distro, metadata.yaml's."""
    with open(next(bag.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream)
        profile = reader.get_header().profile
        records = [r for r in reader.iter_metadata() if r.name == 'rosbag2']
    assert len(records) == 1, records
    embedded = yaml.safe_load(records[0].metadata['serialized_metadata'])
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    return profile, embedded['ros_distro'], info['ros_distro']


@pytest.fixture
def bag(tmp_path):
    path = tmp_path / 'bag'
    with BagWriter(path) as writer:
        connection = writer.add_connection('/clock', 'rosgraph_msgs/msg/Clock',
                                           typestore=wire.TYPESTORE)
        msg = wire.TYPESTORE.types['rosgraph_msgs/msg/Clock'](
            clock=wire.TYPESTORE.types['builtin_interfaces/msg/Time'](sec=1, nanosec=0))
        writer.write(connection, 10**9, wire.TYPESTORE.serialize_cdr(msg, connection.msgtype))
    return path


def test_a_bag_says_jazzy_in_both_metadata(bag):
    assert ROS_DISTRO == 'jazzy'
    assert distros(bag) == ('ros2', 'jazzy', 'jazzy')


def test_a_recovered_bag_says_jazzy_too(bag):
    (bag / 'metadata.yaml').unlink()              # as a killed run leaves it
    assert recover_bag(bag) == {'/clock': 1}
    assert distros(bag) == ('ros2', 'jazzy', 'jazzy')
