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
A ROS_DOMAIN_ID that no participant on this machine is using now.

A random domain in 10-99 collides with another run on the same machine once in 90 draws,
and a foreign run on the same Δt grid would pass every screening of the controller. Fast DDS
gives the first participant of domain d the metatraffic unicast port 7410 + 250·d (the RTPS
well-known ports, d0 = 10, PB = 7400, DG = 250): while that port is bound on localhost, the
domain is in use. This picks a random domain whose port is free. A domain taken by a process
that starts between the check and our first participant is not seen; that window is a few
seconds wide, against a run's lifetime before. Among dftc_sim runs :func:`claimed_domain`
closes it: a machine-wide lock is held from the pick until the caller's first participant
has bound the domain's port, so a second run that picks meanwhile waits and then sees it
taken.

    python -m dftc_ros.sim.domain        # prints one, e.g. for ROS_DOMAIN_ID=$(...)
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
import random
import socket
import tempfile

PORT_BASE, DOMAIN_GAIN, METATRAFFIC_UNICAST = 7400, 250, 10
LOW, HIGH = 10, 100  # 0-101 are the domain ids that are safe on Linux; 0-9 are often taken


def domain_in_use(domain: int) -> bool:
    """Tell whether the first participant's metatraffic unicast port of ``domain`` is bound."""
    port = PORT_BASE + DOMAIN_GAIN * domain + METATRAFFIC_UNICAST
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(('0.0.0.0', port))
        except OSError:
            return True
    return False


def free_domain_id(low: int = LOW, high: int = HIGH, rng: random.Random | None = None) -> int:
    """
    Pick a random domain id in [low, high) that :func:`domain_in_use` says is free.

    If every one is in use (or the check cannot bind at all), a random one of the range.
    """
    rng = rng or random.SystemRandom()
    candidates = list(range(low, high))
    rng.shuffle(candidates)
    for domain in candidates:
        if not domain_in_use(domain):
            return domain
    return candidates[0]


#: The lock of :func:`claimed_domain`, one per machine (all users share the temporary folder).
LOCK_PATH = Path(tempfile.gettempdir()) / 'dftc_ros-domain.lock'


@contextlib.contextmanager
def claimed_domain(domain: int | None = None, lock_path: Path = LOCK_PATH):
    """
    Yield ``domain``, or a free one, while holding the machine-wide picker lock.

    Create the run's first DDS participant inside the ``with``: once it exists the domain's
    port is bound and the next picker, which waited for the lock, sees the domain in use.
    Without a lock file (a read-only temporary folder) it picks without the lock.
    """
    import fcntl
    try:
        fd = os.open(lock_path, os.O_RDONLY | os.O_CREAT, 0o666)
    except OSError:
        fd = None
    try:
        if fd is not None:
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield free_domain_id() if domain is None else domain
    finally:
        if fd is not None:
            os.close(fd)  # releases the lock


if __name__ == '__main__':
    print(free_domain_id())
