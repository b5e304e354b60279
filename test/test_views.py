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
The views (docs/views.md): desired_path, flown_path, certificate_fields, and the layouts.

The bytes the nodes build by hand are read back with rclpy's own deserializer; the paths and
the named certificate are checked on real node processes (a late subscriber gets the
transient-local desired_path); every topic and field that the shipped Foxglove and
PlotJuggler layouts name is one that the nodes publish, so the layouts cannot rot unseen.
"""

import importlib
import json
import math
import os
import re
import xml.etree.ElementTree as ET

from conftest import CONFIG, wait_until
from dftc_ros.config import load_params
from dftc_ros.core.monitor import OK, WARN
from dftc_ros.core.trajectory import trajectory_from
from dftc_ros.ros import conversions as cv
from dftc_ros.ros import qos
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

ENU = os.path.join(CONFIG, 'enu_helix.yaml')
FOXGLOVE = os.path.join(CONFIG, 'foxglove_layout.json')
PLOTJUGGLER = os.path.join(CONFIG, 'plotjuggler_layout.xml')
RVIZ = os.path.join(CONFIG, 'views.rviz')


# -- the bytes --------------------------------------------------------------------------------
@pytest.mark.parametrize('frame', ['odom', 'odom_ned', 'a', 'map12'])
@pytest.mark.parametrize('n', [0, 1, 2, 7])
def test_path_bytes_read_back_as_the_path(frame, n):
    rng = np.random.default_rng(n)
    stamps = 1_700_000_000_123_456_789 + np.arange(n, dtype=np.int64) * 30_000_000
    xyz = rng.normal(size=(n, 3))
    msg = deserialize_message(cv.path_cdr(stamps, xyz, frame, 5_000_000_001), Path)
    assert (msg.header.frame_id, cv.from_time(msg.header.stamp)) == (frame, 5_000_000_001)
    assert len(msg.poses) == n
    for i, pose in enumerate(msg.poses):
        assert pose.header.frame_id == frame
        assert cv.from_time(pose.header.stamp) == stamps[i]          # exact, not via floats
        p, q = pose.pose.position, pose.pose.orientation
        assert (p.x, p.y, p.z) == tuple(xyz[i])
        assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 1.0)


@pytest.mark.parametrize('frame', ['odom', 'odom_ned', 'xy'])
def test_named_certificate_bytes_read_back_exactly(frame):
    values = [0.03, 1e-27, -0.5, 1 / 3, -2.0, 5e-324, 0.0, 1e300, -1e-300, 7.0, 8.0, 9.0,
              10.0, -0.0, 1.0, 45.89]
    msg = deserialize_message(cv.certificate_fields_cdr(values, 30_000_000, frame, WARN),
                              DiagnosticArray)
    assert (msg.header.frame_id, cv.from_time(msg.header.stamp)) == (frame, 30_000_000)
    (status,) = msg.status
    assert (status.level, status.name, status.message, status.hardware_id) == (
        bytes([WARN]), cv.CERTIFICATE_STATUS, '', '')
    assert [kv.key for kv in status.values] == list(cv.CERTIFICATE_KEYS)
    assert [float(kv.value) for kv in status.values] == values   # repr: the same doubles
    assert cv.CERTIFICATE_KEYS[:-1] == cv.CERTIFICATE_FIELDS


# -- the nodes --------------------------------------------------------------------------------
def start_loop(launch, *controller):
    args = ['--params-file', ENU]
    return {name: launch(name, *args, *own)
            for name, own in (('fts_controller', controller), ('trajectory_publisher', ()),
                              ('lgvi_plant', ('-p', 't_final:=0.0')))}


@pytest.mark.ros
def test_desired_path_reaches_a_late_subscriber_in_the_world_frame(launch, probe):
    start_loop(launch)
    sub, odom = probe.collect(Odometry, 'odom')
    probe.matched(sub)
    wait_until(lambda: len(odom) > 100, 30, 'the loop to fly 1 s')
    # subscribed long after the one message went out: transient local delivers it
    late, paths = probe.collect(Path, 'desired_path', qos.PATH)
    wait_until(lambda: paths, 20, 'desired_path for a late subscriber')
    path = paths[0]
    settings = load_params(ENU)['trajectory_publisher']
    helix = trajectory_from(settings)
    assert path.header.frame_id == 'odom' and cv.from_time(path.header.stamp) == 0  # sim t = 0
    assert len(path.poses) == 1000                                  # path_points
    stamps = [cv.from_time(p.header.stamp) for p in path.poses]
    assert stamps[0] == 0 and stamps[-1] == 30 * 10**9                # path_duration
    assert np.all(np.diff(stamps) > 0)
    for pose in path.poses[::97]:
        assert pose.header.frame_id == 'odom'
        t = cv.from_time(pose.header.stamp) * 1e-9
        p = pose.pose.position
        assert (p.x, p.y, p.z) == pytest.approx(tuple(helix.sample(t).position), abs=1e-9)
    time_seen = len(paths)
    wait_until(lambda: len(odom) > 300, 30, 'the loop to fly on')
    assert len(paths) == time_seen == 1   # sent once, not per sample


@pytest.mark.ros
def test_flown_path_is_bounded_decimated_and_follows_the_odometry(launch, probe):
    start_loop(launch, '-p', 'flown_path_period:=0.05', '-p', 'flown_path_length:=6')
    sub, odom = probe.collect(Odometry, 'odom', qos.RECORDER)
    flown_sub, flown = probe.collect(Path, 'flown_path', qos.PATH)
    probe.matched(sub, flown_sub)
    wait_until(lambda: len(flown) >= 10, 30, 'ten flown_path messages')
    states = {cv.from_time(m.header.stamp): cv.odometry_to_state(m).position
              for m in list(odom)}
    sizes = [len(m.poses) for m in list(flown)]
    assert max(sizes) == 6 and sizes[-1] == 6                       # flown_path_length
    assert sizes == sorted(sizes)                                   # grows up to its bound
    last = list(flown)[-1]
    assert last.header.frame_id == 'odom'
    stamps = [cv.from_time(p.header.stamp) for p in last.poses]
    assert np.all(np.diff(stamps) > 0) and cv.from_time(last.header.stamp) == stamps[-1]
    # decimated: the lockstep loop steps far faster than 20 Hz, so poses are many samples apart
    assert min(np.diff(stamps)) > 10**7
    wait_until(lambda: stamps[-1] in {cv.from_time(m.header.stamp) for m in list(odom)}, 10,
               'the odometry of the last pose')
    states = {cv.from_time(m.header.stamp): cv.odometry_to_state(m).position
              for m in list(odom)}
    for pose in last.poses:
        p = pose.pose.position
        if cv.from_time(pose.header.stamp) in states:
            assert (p.x, p.y, p.z) == tuple(states[cv.from_time(pose.header.stamp)])


@pytest.mark.ros
def test_named_certificate_carries_the_certificate_and_the_thrust(launch, probe):
    start_loop(launch)
    subs = [probe.collect(t, name) for t, name in
            ((Float64MultiArray, 'certificate'), (DiagnosticArray, 'certificate_fields'),
             (WrenchStamped, 'force_setpoint'))]
    probe.matched(*(s for s, _ in subs))
    certificates, named, forces = (box for _, box in subs)
    wait_until(lambda: len(named) > 200, 30, '200 named certificates')
    by_t = {round(m.data[0] * 1e9): list(m.data) for m in list(certificates)}
    force = {cv.from_time(m.header.stamp): m.wrench.force for m in list(forces)}
    checked = 0
    for msg in list(named)[:200]:
        ns = cv.from_time(msg.header.stamp)
        (status,) = msg.status
        assert msg.header.frame_id == 'odom' and status.level in (bytes([OK]), bytes([WARN]))
        values = {kv.key: float(kv.value) for kv in status.values}
        assert tuple(values) == cv.CERTIFICATE_KEYS
        if ns in by_t and ns in force:
            assert [values[k] for k in cv.CERTIFICATE_FIELDS] == by_t[ns]
            f = force[ns]
            assert values['thrust'] == pytest.approx(math.hypot(f.x, f.y, f.z), rel=1e-15)
            checked += 1
    assert checked > 150


# -- the layouts ------------------------------------------------------------------------------
#: What the nodes publish (relative names, as in a run without a namespace) and their fields.
PUBLISHED = {
    '/desired_path': Path, '/flown_path': Path, '/odom': Odometry,
    '/force_setpoint': WrenchStamped, '/certificate': Float64MultiArray,
    '/certificate_fields': DiagnosticArray,
}


def has_field(msg_type, fields: list[str]) -> bool:
    """Tell whether the dotted ``fields`` lead through ``msg_type``'s definition to a value."""
    for name in fields:
        name = re.sub(r'\[[^\]]*\]$', '', name)
        types = msg_type.get_fields_and_field_types()
        if name not in types:
            return False
        kind = re.sub(r'^sequence<(.*?)(, \d+)?>$', r'\1', types[name])
        if '/' in kind:
            package, _, message = kind.partition('/')
            msg_type = getattr(importlib.import_module(f'{package}.msg'), message)
    return True


FOXGLOVE_PATH = re.compile(r'^(?P<topic>/[A-Za-z0-9_/]+?)(?P<rest>(\.[A-Za-z_][A-Za-z0-9_]*'
                           r'(\[[^\]]*\])?(\{[^}]*\})?)*)$')


def foxglove_paths(layout: dict) -> list[str]:
    return [p['value'] for config in layout['configById'].values()
            for p in config.get('paths', [])]


def test_the_foxglove_layout_names_only_what_the_nodes_publish():
    layout = json.loads(open(FOXGLOVE, encoding='utf-8').read())
    panels = layout['configById']
    assert set(panels) == set(re.findall(r'[A-Za-z0-9 ]+![A-Za-z0-9]+', json.dumps(
        layout['layout']))), 'every panel in the layout tree has a config, and only those'
    paths = foxglove_paths(layout)
    assert paths, 'the Plot panels plot something'
    plotted = set()
    for path in paths:
        match = FOXGLOVE_PATH.match(path)
        assert match, f'not a Foxglove message path: {path}'
        topic, rest = match['topic'], match['rest']
        assert topic in PUBLISHED, f'{path}: no node publishes {topic}'
        fields = [f for f in re.split(r'\.(?![^{]*\})', rest) if f]
        assert has_field(PUBLISHED[topic], [re.sub(r'\{.*\}', '', f) for f in fields]), path
        for key in re.findall(r'\{key=="([^"]+)"\}', path):
            assert topic == '/certificate_fields' and key in cv.CERTIFICATE_KEYS, path
            plotted.add(key)
    assert {'ex', 'ey', 'ez', 'V', 'thrust'} <= plotted
    three_d = [c for name, c in panels.items() if name.startswith('3D!')]
    assert len(three_d) == 1
    topics = three_d[0]['topics']
    assert {'/desired_path', '/flown_path'} <= {t for t, s in topics.items() if s['visible']}
    assert set(topics) <= set(PUBLISHED)
    assert three_d[0]['followTf'] == 'odom'              # the world frame of the bundled configs


def test_the_plotjuggler_layout_names_only_series_the_parser_makes():
    root = ET.parse(PLOTJUGGLER).getroot()
    curves = [c.get('name') for c in root.iter('curve')]
    assert curves
    # the series PlotJuggler's ROS 2 parser makes (plotjuggler ParserROS): a DiagnosticArray
    # gives /topic/<name>/<key> (hardware_id empty), any other message /topic/<field>/<field>
    named = {f'/certificate_fields/{cv.CERTIFICATE_STATUS}/{key}' for key in cv.CERTIFICATE_KEYS}
    plotted = set()
    for curve in curves:
        if curve.startswith('/certificate_fields/'):
            assert curve in named, curve
            plotted.add(curve.rsplit('/', 1)[-1])
            continue
        topic = next((t for t in PUBLISHED if curve.startswith(t + '/')), None)
        assert topic is not None, f'{curve}: no node publishes its topic'
        assert has_field(PUBLISHED[topic], curve[len(topic) + 1:].split('/')), curve
    assert {'ex', 'ey', 'ez', 'V', 'thrust'} <= plotted


def test_the_rviz_config_shows_both_paths_transient_local():
    text = open(RVIZ, encoding='utf-8').read()
    for topic in ('/desired_path', '/flown_path'):
        block = text[text.index(f'Value: {topic}') - 400:text.index(f'Value: {topic}') + 50]
        assert 'Durability Policy: Transient Local' in block, topic
    assert 'Fixed Frame: odom' in text


@pytest.mark.ros
def test_a_late_recorder_keeps_the_views_in_its_bag(launch, probe, tmp_path):
    from dftc_ros.sim.recorder import BagRecorder, view_topics
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    start_loop(launch)
    sub, odom = probe.collect(Odometry, 'odom')
    probe.matched(sub)
    wait_until(lambda: len(odom) > 100, 30, 'the loop to fly 1 s')
    # started after desired_path went out: it subscribes transient local and still gets it
    # (the probe's executor runs its callbacks)
    recorder = BagRecorder(probe.node, tmp_path / 'bag', view_topics(''), lambda t: qos.RECORDER)
    try:
        wait_until(lambda: recorder.heard(['/desired_path', '/flown_path', '/certificate_fields']),
                   20, 'the views in the bag')
    finally:
        with probe.lock:
            recorder.close()
    (mcap_file,) = (tmp_path / 'bag').glob('*.mcap')
    seen = {}
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            seen.setdefault(channel.topic, []).append(msg)
    assert len(seen['/desired_path']) == 1 and len(seen['/desired_path'][0].poses) == 1000
    keys = [kv.key for kv in seen['/certificate_fields'][0].status[0].values]
    assert keys == list(cv.CERTIFICATE_KEYS)
    assert seen['/flown_path'][0].header.frame_id == 'odom'
