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
Record topics into a rosbag2 bag (MCAP storage) and read a run back from it.

The recorder subscribes with ``raw=True`` and writes the serialized CDR bytes as they came
off the wire, so the bag holds exactly what crossed DDS; ``rosbags`` writes the rosbag2
metadata that ``ros2 bag info`` and Foxglove read.

A recorder that woke for every message would cost the loop it records one executor cycle
(about 0.2 ms of CPU here, most of it rclpy building its wait set) per message, three or four
a step. :meth:`BagRecorder.drain` takes every waiting message of every topic at once, so its
thread (:func:`spin_recording`) wakes once per ``period`` and records what piled up in the
deep subscriber queues meanwhile; the receive stamps in the bag are then those of the take,
to within ``period``.

A bag must survive the death of its writer. The MCAP writer keeps a chunk (up to 1 MiB) in
memory and writes the summary and ``metadata.yaml`` only when it is closed: a ``kill -9``
would lose both. :meth:`BagRecorder.flush` writes the pending chunk out every
``flush_period`` (1 s), so the file always holds the run up to the last second, and
:func:`recover_bag` (``dftc_sim --recover BAG``) rewrites such an unfinished bag into a
complete one. A write that fails (``ENOSPC``: the disk is full) stops the recording and is
kept in :attr:`BagRecorder.error` for the supervisor, which ends the run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import shutil
import struct
import threading
import time

from dftc_ros.core.errors import PreviewError
from dftc_ros.core.settings import steps_for
from dftc_ros.core.simulate import metrics_of, Run
from dftc_ros.core.timing import dt_nanoseconds, NANOSECONDS, sample_index
from dftc_ros.ros import wire
from dftc_ros.ros.conversions import CERTIFICATE_FIELDS, rotate
from dftc_ros.sim import RunFailedError
import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

TYPESTORE = wire.TYPESTORE
#: The certificate's number of fields.
CERTIFICATE_VALUES = len(CERTIFICATE_FIELDS)
#: The bag's ros_distro (metadata.yaml and the MCAP's rosbag2 record): whose rclpy recorded it.
ROS_DISTRO = 'jazzy'
#: rclpy's infinite Duration as rosbag2 writes it into metadata.yaml.
INFINITE = QosTime(9223372036, 854775807)
#: Topics whose repeats of one stamp are re-sends of one sample (the lockstep plant's
#: heartbeat and re-sends, and the controller's repeated answers): one is recorded.
ONE_PER_STAMP = ('odom', 'force_setpoint', 'accel_setpoint', 'certificate',
                 'certificate_fields')
#: The views' paths (docs/views.md): published once (desired_path) or every flown_path_period
#: with transient local durability; recorded with it, so a recorder that starts late has them.
LATCHED = ('desired_path', 'flown_path')


def offered_qos(topic_name: str) -> list[Qos]:
    """Return the QoS the topic's publisher offers (dftc_ros.ros.qos), as rosbag2 records it."""
    from dftc_ros.ros import qos as profiles
    base = topic_name.rsplit('/', 1)[-1]
    profile = {'clock': profiles.CLOCK, 'diagnostics': profiles.DIAGNOSTICS,
               **dict.fromkeys(LATCHED, profiles.PATH)}.get(base, profiles.CONTROL)
    if base == 'rosout':             # rclpy's /rosout: reliable, transient local, 1000 deep
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        profile = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return [Qos(QosHistory.__members__[profile.history.name], profile.depth,
                QosReliability.__members__[profile.reliability.name],
                QosDurability.__members__[profile.durability.name], INFINITE, INFINITE,
                QosLiveliness.__members__[profile.liveliness.name], INFINITE, False)]


@dataclass(frozen=True)
class Topic:
    """A recorded topic: its resolved name, rosbag2 type name and rclpy message class."""

    name: str
    msgtype: str
    cls: type


def view_topics(namespace: str) -> list[Topic]:
    """
    Return the topics of the views (docs/views.md) under ``namespace``, recorded beside the loop.

    ``certificate_fields`` (the certificate by name, one per sample), ``desired_path`` and
    ``flown_path``: what the shipped Foxglove and PlotJuggler layouts show from a bag.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Path
    ns = namespace.rstrip('/')
    return [Topic(f'{ns}/certificate_fields', 'diagnostic_msgs/msg/DiagnosticArray',
                  DiagnosticArray),
            Topic(f'{ns}/desired_path', 'nav_msgs/msg/Path', Path),
            Topic(f'{ns}/flown_path', 'nav_msgs/msg/Path', Path)]


def sample_key(msgtype: str, data) -> int | float | None:
    """
    Return what tells one sample from the next: the header stamp, or the certificate's t.

    The certificate's ``data`` (its fields, t first) is the message's last member, so t is
    the float64 ``len(CERTIFICATE_FIELDS)`` from the end: read in place, not decoded.
    """
    try:
        if msgtype == 'std_msgs/msg/Float64MultiArray':
            return struct.unpack_from('<d', data, len(data) - 8 * CERTIFICATE_VALUES)[0]
        return header_stamp_ns(data)
    except struct.error:                # too short: keep it, as it came
        return None


def header_stamp_ns(data) -> int:
    """Stamp (ns) of a serialized message that starts with std_msgs/Header (CDR, 4-byte head)."""
    sec, nanosec = struct.unpack_from('<iI', data, 4)
    return sec * NANOSECONDS + nanosec


def subscription_qos(topic: Topic, profile):
    """
    ``profile``, made transient local for the :data:`LATCHED` topics.

    A volatile reader never gets what a transient-local writer sent before it matched: the
    one desired_path of a run would be missing from the bag of a recorder that came late.
    """
    if topic.name.rsplit('/', 1)[-1] not in LATCHED:
        return profile
    from rclpy.qos import DurabilityPolicy, QoSProfile
    return QoSProfile(history=profile.history, depth=profile.depth,
                      reliability=profile.reliability,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


class BagWriter(Writer):
    """
    rosbags' rosbag2 Writer (version 9, MCAP) whose bag says ``ros_distro: jazzy``.

    rosbags 0.11.9 writes ``ros_distro: rosbags`` into both copies of the bag's metadata,
    metadata.yaml and the MCAP file's ``rosbag2`` metadata record (``Writer.close``), and has
    no option for it: both are rewritten here, the record as it is handed to the storage.
    """

    def __init__(self, path):
        super().__init__(path, version=9, storage_plugin=StoragePlugin.MCAP)

    def close(self):
        """Write the summary and both metadata, with ``ros_distro`` set to ``ROS_DISTRO``."""
        ours = f'ros_distro: {ROS_DISTRO}'
        close = self.storage.close
        self.storage.close = lambda version, text: close(
            version, text.replace('ros_distro: rosbags', ours))
        super().close()
        self.metapath.write_text(self.metapath.read_text().replace('ros_distro: rosbags', ours))


class BagRecorder:
    """Subscriptions of ``node`` to ``topics`` written into an MCAP rosbag2 at ``path``."""

    def __init__(self, node, path, topics, qos, on_message=None):
        self.path = Path(path)
        self.writer = BagWriter(self.path)
        self.writer.open()
        self.lock = threading.Lock()
        self.counts = {}
        self.closed = False
        self.error: OSError | None = None  # the write that failed; nothing is written after it
        self.on_message = on_message
        self.subscriptions = []       # (subscription, its record callback)
        for topic in topics:
            connection = self.writer.add_connection(
                topic.name, topic.msgtype, typestore=TYPESTORE,
                offered_qos_profiles=offered_qos(topic.name))
            self.counts[topic.name] = 0
            record = self._callback(topic, connection)
            self.subscriptions.append((node.create_subscription(
                topic.cls, topic.name, record, subscription_qos(topic, qos(topic)), raw=True),
                record))

    def _callback(self, topic, connection):
        one_per_stamp = topic.name.rsplit('/', 1)[-1] in ONE_PER_STAMP
        last = [None]                   # the stamp (or t) of the last sample recorded

        def record(data):
            if one_per_stamp:
                stamp = sample_key(topic.msgtype, data)
                if stamp is not None and stamp == last[0]:
                    return              # a re-send of the sample already recorded
                last[0] = stamp
            with self.lock:
                if self.closed:
                    return
                try:
                    self.writer.write(connection, time.time_ns(), data)
                except OSError as error:
                    self._fail(error)
                    return
                self.counts[topic.name] += 1
            if self.on_message is not None:
                self.on_message(topic.name, data)
        return record

    def drain(self) -> int:
        """
        Record every message now waiting on any topic, in order per topic; return the count.

        It takes from the subscriptions' handles as rclpy's own executor and
        ``wait_for_message`` do, so it must run on the thread that spins the node.
        """
        taken = 0
        for subscription, record in self.subscriptions:
            while True:
                with subscription.handle:
                    info = subscription.handle.take_message(subscription.msg_type, True)
                if info is None:
                    break
                record(info[0])
                taken += 1
        return taken

    def heard(self, topics) -> bool:
        """Tell whether at least one message of each of ``topics`` has been recorded."""
        return not self.silent(topics)

    def silent(self, topics) -> list[str]:
        """Those of ``topics`` of which nothing has been recorded yet."""
        with self.lock:
            return [t for t in topics if self.counts.get(t, 0) == 0]

    def flush(self) -> None:
        """
        Write the pending chunk to the file now: a killed recorder loses only what came later.

        rosbags' MCAP writer (pinned in .ci/requirements.txt) keeps the chunk being filled in
        ``storage.chunk`` and writes it with ``storage.close_chunk()``; this calls that early.
        """
        with self.lock:
            if self.closed:
                return
            storage = self.writer.storage
            try:
                if storage.chunk.msgs:
                    storage.close_chunk()
                storage.bio.flush()
            except OSError as error:
                self._fail(error)

    def _fail(self, error: OSError) -> None:
        """Stop recording after a failed write (the lock is held); keep what is in the file."""
        self.error = error
        self.closed = True
        try:
            self.writer.storage.bio.flush()
        except OSError:
            pass  # still no room: the chunks written before stay readable (recover_bag)

    def close(self):
        """Finish the bag (summary, metadata.yaml); after a failed write, leave the file as is."""
        with self.lock:
            if self.error is None and not self.closed:
                self.closed = True
                try:
                    self.writer.close()
                except OSError as error:
                    self.error = error


#: The topics of the loop that a run is rebuilt from, by their name under the run's namespace.
LOOP_SAMPLES = ('odom', 'force_setpoint', 'reference', 'certificate')


def run_from_bag(path, namespace: str, dt: float, t_final: float, scheme: str,
                 first: int = 0, dropped=frozenset()) -> Run:
    """
    Rebuild a :class:`Run` from the messages of a bag, so run.csv shows the wire.

    It reads odom, force_setpoint, reference and certificate; a stamp becomes the sample
    index k by ``core.timing.sample_index``, the rule of the nodes, and the figures of merit
    come from ``core.simulate.metrics_of``, as an offline run accumulates them. The
    certificate is read by the labels of its own layout (``t``, ``evx`` ..., ``V``,
    ``V_position``, ``saturated``). The samples are k = ``first`` ... N: a controller on a
    timer under ``rotorpy_plant``'s /clock answers first at t_1. Odometry stamped off the
    grid (a plant that publishes at its own rate) is skipped; a twist given in the body frame
    is rotated into the world frame. The samples ``dropped`` (the plant's injected odometry
    dropout: no odometry, so no answer) are left out of the run.

    Raises
    ------
    RunFailedError
        If a sample k = ``first`` ... N is missing for any of those topics (the message counts how
        many of each), or a stamp is off the Δt grid.

    """
    n = steps_for(t_final, dt)
    samples = read_samples(path, namespace, dt, off_grid_odometry=first > 0)
    missing = missing_samples(samples, n, first, dropped)
    if any(missing.values()):
        label = next(name for name, count in missing.items() if count)
        lost = next(k for k in range(first, n + 1)
                    if k not in samples[label] and k not in dropped)
        raise RunFailedError(f'the bag {path} lacks {label} for sample k = {lost} '
                             f'({sum(missing.values())} samples missing in all: '
                             f'{per_topic(missing, n, first)})')
    odom, force, desired, cert = (samples[name] for name in LOOP_SAMPLES)
    ks = [k for k in range(first, n + 1) if k not in dropped]
    t = np.array([k * dt for k in ks])
    position = np.array([odom[k][0] for k in ks])
    desired_position = np.array([desired[k] for k in ks])
    c = [cert[k] for k in ks]
    series = {'t': t, 'position': position, 'velocity': np.array([odom[k][1] for k in ks]),
              'desired': desired_position, 'force': np.array([force[k] for k in ks]),
              'position_error': position - desired_position,
              'velocity_error': np.array([(r['evx'], r['evy'], r['evz']) for r in c]),
              'lyapunov': np.array([r['V'] for r in c]),
              'position_lyapunov': np.array([r['V_position'] for r in c]),
              'saturated': np.array([r['saturated'] > 0.5 for r in c])}
    metrics, settling = metrics_of(t, series['lyapunov'], series['position_error'],
                                   series['force'])
    return Run(scheme, dt, t_final, metrics, settling, np.zeros((), dtype=bool), '', series)


def read_samples(path, namespace: str, dt: float, off_grid_odometry: bool = False) -> dict:
    """
    {topic: {k: sample}} of the :data:`LOOP_SAMPLES` topics in a bag, first sample per k.

    Odometry is (position, world-frame velocity). With ``off_grid_odometry`` an odometry
    stamped off the Δt grid is skipped (a plant publishing at its own rate), not refused. A
    force stamped off the grid is skipped: the controller stamps a failsafe output there when
    no sample waits for it (after the end of a run, or while the stream is lost), so that it
    answers no sample.

    Raises
    ------
    RunFailedError
        If a stamp of the reference, the certificate or (on the grid) the odometry is off the
        Δt grid, or a certificate lacks one of its labels.

    """
    dt_ns = dt_nanoseconds(dt)
    prefix = namespace.rstrip('/')
    topics = {f'{prefix}/{name}': name for name in LOOP_SAMPLES}
    samples = {name: {} for name in LOOP_SAMPLES}
    odom, force, desired, cert = (samples[name] for name in LOOP_SAMPLES)
    with Reader(path) as reader:
        for connection, _, raw in reader.messages():
            name = topics.get(connection.topic)
            if name is None:
                continue
            msg = TYPESTORE.deserialize_cdr(raw, connection.msgtype)
            try:
                if name == 'odom':
                    if off_grid_odometry and _ns(msg.header.stamp) % dt_ns:
                        continue
                    odom.setdefault(_index(msg.header.stamp, dt_ns), _odometry(msg))
                elif name == 'force_setpoint':
                    if _ns(msg.header.stamp) % dt_ns:
                        continue  # a failsafe output between samples: it answers none
                    f = msg.wrench.force
                    force.setdefault(_index(msg.header.stamp, dt_ns), (f.x, f.y, f.z))
                elif name == 'certificate':
                    labels = msg.layout.dim[0].label.split(',') if msg.layout.dim else []
                    values = dict(zip(labels, np.asarray(msg.data, dtype=float).tolist()))
                    cert.setdefault(sample_index(round(values['t'] * NANOSECONDS), dt_ns),
                                    values)
                else:  # point i is at header.stamp + time_from_start, as the nodes read it
                    start = _ns(msg.header.stamp)
                    for point in msg.points:
                        tr = point.transforms[0].translation
                        k = sample_index(start + _ns(point.time_from_start), dt_ns)
                        desired.setdefault(k, (tr.x, tr.y, tr.z))
            except PreviewError as error:
                raise RunFailedError(f'the bag {path}: {connection.topic}: {error}') from None
            except (KeyError, IndexError) as error:
                raise RunFailedError(f'the bag {path}: {connection.topic}: a message without '
                                     f'{error}') from None
    return samples


def missing_samples(samples: dict, last: int, first: int = 0, dropped=frozenset()) -> dict:
    """Count, per topic, the samples k = ``first`` ... ``last`` (not ``dropped``) it lacks."""
    return {name: sum(1 for k in range(first, last + 1) if k not in table and k not in dropped)
            for name, table in samples.items()}


def per_topic(missing: dict, last: int, first: int = 0) -> str:
    """Say ``odom 2675, force_setpoint 2675, ... of k = 0 ... 5000``: one line of counts."""
    return ', '.join(f'{name} {count}' for name, count in missing.items()) + \
        f' of k = {first} ... {last}'


def _odometry(msg) -> tuple:
    """Return (position, world-frame velocity) of a nav_msgs/Odometry (REP-105 frames)."""
    p, v, q = msg.pose.pose.position, msg.twist.twist.linear, msg.pose.pose.orientation
    velocity = np.array((v.x, v.y, v.z))
    if msg.child_frame_id != msg.header.frame_id:
        velocity = rotate(np.array((q.x, q.y, q.z, q.w)), velocity)
    return (p.x, p.y, p.z), tuple(velocity.tolist())


def _ns(stamp) -> int:
    """Integer ns of a builtin_interfaces Time or Duration."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def _index(stamp, dt_ns: int) -> int:
    return sample_index(_ns(stamp), dt_ns)


def spin_recording(executor, recorder: BagRecorder, stop: threading.Event,
                   period: float = 0.005, flush_period: float = 1.0) -> None:
    """
    Spin ``executor`` for a recorder until ``stop``: one wake, then a drain, per ``period`` s.

    The subscriber queues (qos.RECORDER, 1000 deep) hold far more than ``period`` s of a loop.
    Every ``flush_period`` s the pending chunk goes to the file (:meth:`BagRecorder.flush`).
    A shutdown race (the context going down under a take or a wait) ends the thread quietly.
    """
    from rclpy.executors import ExternalShutdownException
    flushed = time.monotonic()
    try:
        while not stop.is_set() and executor.context.ok():
            executor.spin_once(timeout_sec=0.1)
            recorder.drain()
            if time.monotonic() - flushed >= flush_period:
                recorder.flush()
                flushed = time.monotonic()
            stop.wait(period)
    except (ExternalShutdownException, RuntimeError):
        pass


MCAP_MAGIC = b'\x89MCAP0\r\n'
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x03, 0x04, 0x05, 0x06


def _records(data, offset: int = 0):
    """(opcode, body) of each MCAP record from ``offset``; stops at one cut short by a kill."""
    while offset + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, offset)
        end = offset + 9 + length
        if end > len(data):
            return
        yield opcode, data[offset + 9:end]
        offset = end


def _string(body, offset: int) -> tuple[str, int]:
    (length,) = struct.unpack_from('<I', body, offset)
    return bytes(body[offset + 4:offset + 4 + length]).decode(), offset + 4 + length


def unfinished_messages(mcap_path):
    """
    (topic, msgtype, log time in ns, CDR bytes) of every complete message in an MCAP file.

    Reads the records one after the other, as they were written, without the summary that
    a killed writer never wrote: schemas, channels and messages at the top level or inside
    (uncompressed) chunks; a record cut short at the end is left out.

    Raises
    ------
    RunFailedError
        If the file is not MCAP or holds compressed chunks (dftc_sim writes none).

    """
    data = memoryview(Path(mcap_path).read_bytes())
    if bytes(data[:8]) != MCAP_MAGIC:
        raise RunFailedError(f'{mcap_path} is not an MCAP file')
    schemas, channels = {}, {}

    def walk(records):
        for opcode, body in records:
            if opcode == _SCHEMA:
                (sid,) = struct.unpack_from('<H', body)
                schemas[sid], _ = _string(body, 2)
            elif opcode == _CHANNEL:
                cid, sid = struct.unpack_from('<HH', body)
                topic, _ = _string(body, 4)
                channels[cid] = (topic, schemas.get(sid, ''))
            elif opcode == _MESSAGE:
                cid, _, log_time, _ = struct.unpack_from('<HIQQ', body)
                if cid in channels:
                    yield (*channels[cid], log_time, bytes(body[22:]))
            elif opcode == _CHUNK:
                compression, offset = _string(body, 28)
                if compression:
                    raise RunFailedError(f'{mcap_path}: a {compression} chunk; only '
                                         'uncompressed ones can be recovered here')
                (size,) = struct.unpack_from('<Q', body, offset)
                yield from walk(_records(body[offset + 8:offset + 8 + size]))
    yield from walk(_records(data, 8))


def recover_bag(path) -> dict:
    """
    Rewrite an unfinished bag (its writer killed) as a complete one; return {topic: count}.

    ``path`` is the bag folder. Every message that reached the MCAP file is kept (with
    :meth:`BagRecorder.flush`, all but the last second of a run); the new bag replaces the old
    one only once it is written. A bag with a readable ``metadata.yaml`` is left as it is.

    Raises
    ------
    RunFailedError
        If ``path`` holds no MCAP file, or one that cannot be read.

    """
    from rosbags.rosbag2 import Reader as BagReader

    path = Path(path)
    files = sorted(path.glob('*.mcap'))
    if not files:
        raise RunFailedError(f'{path}: no .mcap file to recover')
    if (path / 'metadata.yaml').exists():
        try:
            with BagReader(path) as reader:
                return {c.topic: c.msgcount for c in reader.connections}
        except Exception:  # noqa: BLE001 - any failure to read means: rewrite it
            pass
    staging = path.parent / f'.{path.name}.recovering'
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir()
    counts, connections = {}, {}
    with BagWriter(staging / path.name) as writer:
        for mcap in files:
            for topic, msgtype, log_time, data in unfinished_messages(mcap):
                if topic not in connections:
                    connections[topic] = writer.add_connection(topic, msgtype,
                                                               typestore=TYPESTORE)
                    counts[topic] = 0
                writer.write(connections[topic], log_time, data)
                counts[topic] += 1
    shutil.rmtree(path)
    (staging / path.name).rename(path)
    staging.rmdir()
    return counts
