"""Record topics into a rosbag2 bag (MCAP storage) and read a run back from it.

The recorder subscribes with ``raw=True`` and writes the serialized CDR bytes as they came
off the wire, so the bag holds exactly what crossed DDS; ``rosbags`` writes the rosbag2
metadata that ``ros2 bag info`` and Foxglove read.

A recorder that woke for every message would cost the loop it records one executor cycle
(about 0.2 ms of CPU here, most of it rclpy building its wait set) per message, three or four
a step. :meth:`BagRecorder.drain` takes every waiting message of every topic at once, so its
thread (:func:`spin_recording`) wakes once per ``period`` and records what piled up in the
deep subscriber queues meanwhile; the receive stamps in the bag are then those of the take,
to within ``period``.
"""

from __future__ import annotations

import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from dftc_ros.core.errors import PreviewError
from dftc_ros.core.settings import steps_for
from dftc_ros.core.simulate import Run, metrics_of
from dftc_ros.core.timing import NANOSECONDS, dt_nanoseconds, sample_index
from dftc_ros.ros import wire
from dftc_ros.sim import RunFailedError

TYPESTORE = wire.TYPESTORE


@dataclass(frozen=True)
class Topic:
    """A recorded topic: its resolved name, rosbag2 type name and rclpy message class."""

    name: str
    msgtype: str
    cls: type


def header_stamp_ns(data) -> int:
    """Stamp (ns) of a serialized message that starts with std_msgs/Header (CDR, 4-byte head)."""
    sec, nanosec = struct.unpack_from('<iI', data, 4)
    return sec * NANOSECONDS + nanosec


class BagRecorder:
    """Subscriptions of ``node`` to ``topics`` written into an MCAP rosbag2 at ``path``."""

    def __init__(self, node, path, topics, qos, on_message=None):
        self.path = Path(path)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.lock = threading.Lock()
        self.counts = {}
        self.closed = False
        self.on_message = on_message
        self.subscriptions = []       # (subscription, its record callback)
        for topic in topics:
            connection = self.writer.add_connection(topic.name, topic.msgtype,
                                                    typestore=TYPESTORE)
            self.counts[topic.name] = 0
            record = self._callback(topic, connection)
            self.subscriptions.append((node.create_subscription(
                topic.cls, topic.name, record, qos(topic), raw=True), record))

    def _callback(self, topic, connection):
        def record(data):
            with self.lock:
                if self.closed:
                    return
                self.writer.write(connection, time.time_ns(), data)
                self.counts[topic.name] += 1
            if self.on_message is not None:
                self.on_message(topic.name, data)
        return record

    def drain(self) -> int:
        """Record every message now waiting on any topic, in order per topic; return the count.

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
        """True when at least one message of each of ``topics`` has been recorded."""
        return not self.silent(topics)

    def silent(self, topics) -> list[str]:
        """Those of ``topics`` of which nothing has been recorded yet."""
        with self.lock:
            return [t for t in topics if self.counts.get(t, 0) == 0]

    def close(self):
        with self.lock:
            if not self.closed:
                self.closed = True
                self.writer.close()


def run_from_bag(path, namespace: str, dt: float, t_final: float, scheme: str) -> Run:
    """Rebuild a :class:`Run` from the messages of a bag, so run.csv shows the wire.

    It reads odom, force_setpoint, reference and certificate; a stamp becomes the sample
    index k by ``core.timing.sample_index``, the rule of the nodes, and the figures of merit
    come from ``core.simulate.metrics_of``, as an offline run accumulates them. The
    certificate is read by the labels of its own layout (``t``, ``evx`` ..., ``V``,
    ``V_position``, ``saturated``).

    Raises
    ------
    RunFailedError
        If a sample k = 0 ... N is missing for any of those topics, or a stamp is off the
        Δt grid.
    """
    dt_ns = dt_nanoseconds(dt)
    n = steps_for(t_final, dt)
    prefix = namespace.rstrip('/')
    topics = {f'{prefix}/{name}': name
              for name in ('odom', 'force_setpoint', 'reference', 'certificate')}
    odom, force, cert, desired = {}, {}, {}, {}
    with Reader(path) as reader:
        for connection, _, raw in reader.messages():
            name = topics.get(connection.topic)
            if name is None:
                continue
            msg = TYPESTORE.deserialize_cdr(raw, connection.msgtype)
            try:
                if name == 'odom':
                    p, v = msg.pose.pose.position, msg.twist.twist.linear
                    odom.setdefault(_index(msg.header.stamp, dt_ns),
                                    ((p.x, p.y, p.z), (v.x, v.y, v.z)))
                elif name == 'force_setpoint':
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
    missing = [(label, k) for label, table in (('odom', odom), ('force_setpoint', force),
                                               ('reference', desired), ('certificate', cert))
               for k in range(n + 1) if k not in table]
    if missing:
        label, k = missing[0]
        raise RunFailedError(f'the bag {path} lacks {label} for sample k = {k} '
                             f'({len(missing)} samples missing in all)')
    ks = range(n + 1)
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


def _ns(stamp) -> int:
    """Integer ns of a builtin_interfaces Time or Duration."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def _index(stamp, dt_ns: int) -> int:
    return sample_index(_ns(stamp), dt_ns)


def spin_recording(executor, recorder: BagRecorder, stop: threading.Event,
                   period: float = 0.005) -> None:
    """Spin ``executor`` for a recorder until ``stop``: one wake, then a drain, per ``period`` s.

    The subscriber queues (qos.RECORDER, 1000 deep) hold far more than ``period`` s of a loop.
    A shutdown race (the context going down under a take or a wait) ends the thread quietly.
    """
    from rclpy.executors import ExternalShutdownException
    try:
        while not stop.is_set() and executor.context.ok():
            executor.spin_once(timeout_sec=0.1)
            recorder.drain()
            stop.wait(period)
    except (ExternalShutdownException, RuntimeError):
        pass
