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
Where a stamp becomes a sample index: t_k = k·Δt in integer nanoseconds, one rule.

Every stamp on a control topic is ``k·Δt_ns`` with ``Δt_ns = round(Δt·1e9)``, and every
process (the nodes, the recorder, the offline path) maps it back to k with
:func:`sample_index`, so the floats t_k = k·Δt that the core sees are the same everywhere.
"""

from __future__ import annotations

from dftc_ros.core.errors import PreviewError

NANOSECONDS = 1_000_000_000


def dt_nanoseconds(dt: float) -> int:
    """Δt in integer nanoseconds, the grid step of every stamp."""
    return int(round(dt * 1e9))


def sample_stamp(k: int, dt_ns: int) -> int:
    """Return the stamp of sample k, ns."""
    return k * dt_ns


def sample_index(ns: int, dt_ns: int) -> int:
    """
    K with ns = k·Δt_ns (to within Δt/1000, at least 1 ns).

    Raises
    ------
    PreviewError
        If the stamp is off the Δt grid.

    """
    k, rest = divmod(ns, dt_ns)
    if rest > dt_ns // 2:
        k, rest = k + 1, rest - dt_ns
    if abs(rest) > max(1, dt_ns // 1000):
        raise PreviewError(f'stamp {ns / NANOSECONDS:.9f} s is not on the '
                           f'Δt = {dt_ns / NANOSECONDS:g} s grid')
    return k


class Timeline:
    """
    Which samples of a stream continue it: the rule for stamps that jump.

    A sample at or after the last one, less than ``max_gap`` samples ahead, continues the
    stream. One far ahead of it or behind it (a simulator reset, a clock that jumped, a
    single bad stamp) is refused, and held as a candidate: if the next sample continues the
    candidate instead of the old stream, the stream has really moved, and the timeline
    restarts there (``resynchronised``). So one far-future outlier never poisons the stream,
    and a reset costs one sample.
    """

    def __init__(self, max_gap: int):
        self.max_gap = max_gap
        self.last: int | None = None
        self.candidate: int | None = None

    def continues(self, k: int, last: int | None) -> bool:
        return last is None or 0 <= k - last <= self.max_gap

    def accept(self, k: int) -> str:
        """'next', 'repeat', 'gap', 'resynchronised' (accepted), or 'refused' (not)."""
        if self.continues(k, self.last):
            kind = ('next' if self.last is None or k == self.last + 1 else
                    'repeat' if k == self.last else 'gap')
            self.last, self.candidate = k, None
            return kind
        if self.candidate is not None and self.continues(k, self.candidate):
            self.last, self.candidate = k, None
            return 'resynchronised'
        self.candidate = k
        return 'refused'

    def restart(self) -> None:
        """Forget the stream: the next sample starts it."""
        self.last = self.candidate = None


class SampleClock:
    """
    A controller's own sample times t_k = t_0 + k·Δt (ns), from the ticks of a timer.

    The first tick sets t_0. Each later tick is mapped to the nearest k; a tick that maps to
    the k last sampled is ``None`` (a timer that fired twice); one before it (the node clock
    went back: a simulator reset) or more than ``max_jump`` samples after it (a jump forward)
    restarts the grid there, and says so with ``restarted``.
    """

    def __init__(self, dt_ns: int, max_jump: int):
        self.dt_ns, self.max_jump = dt_ns, max_jump
        self.start: int | None = None
        self.k: int | None = None
        self.restarted = False

    def tick(self, now: int) -> tuple[int, int] | None:
        """(k, t_k in ns) for a tick at ``now`` (ns), or None for a repeated one."""
        self.restarted = False
        if self.start is not None:
            k = round((now - self.start) / self.dt_ns)
            if self.k is not None and (k < self.k or k - self.k > self.max_jump):
                self.restarted = True
                self.start = None
            elif self.k is not None and k == self.k:
                return None
        if self.start is None:
            self.start, k = now, 0
        self.k = k
        return k, self.start + k * self.dt_ns

    def restart(self) -> None:
        self.start = self.k = None
