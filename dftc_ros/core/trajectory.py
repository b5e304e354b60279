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
Desired trajectories b_d(t), their preview on the Δt grid, and the buffer of received points.

Each trajectory gives position (m), velocity (m/s) and acceleration (m/s²) in the world frame
at a time t (s). ``preview(k, dt, n)`` samples t_k, t_{k+1}, ..., t_{k+n-1} with
``t_j = j·dt`` (computed from the index, never accumulated, so every consumer sees the same
floats).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
import math

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.params import TRAJECTORY
import numpy as np

_ZERO = np.zeros(3)


@dataclass(frozen=True, eq=False)
class ReferencePoint:
    """b_d, v_d, a_d at one instant, world frame (m, m/s, m/s²), arrays of shape (3,)."""

    position: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: _ZERO)
    acceleration: np.ndarray = field(default_factory=lambda: _ZERO)


#: b_d at t_k, t_{k+1}, ...: the reference points a law is given for sample k.
Preview = tuple[ReferencePoint, ...]


class Trajectory:
    """Interface: ``sample(t) -> ReferencePoint`` and ``preview(k, dt, n) -> Preview``."""

    def sample(self, t: float) -> ReferencePoint:  # pragma: no cover - interface
        raise NotImplementedError

    def preview(self, k: int, dt: float, n: int = 3) -> Preview:
        """Sample the ``n`` grid points t_k ... t_{k+n-1}, t_j = j·dt."""
        if not dt > 0.0:
            raise InvalidParameterError(f'preview dt must be positive, got {dt!r}')
        return tuple(self.sample((k + i) * dt) for i in range(n))


@dataclass(frozen=True)
class Helix(Trajectory):
    """The paper's helix: x = c_x + r_x sin ωt, y = c_y + r_y cos ωt, z = c_z + c t (Sec. V)."""

    radius_x: float = 0.4
    radius_y: float = 0.6
    omega: float = math.pi
    climb_rate: float = 0.4
    centre: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ('radius_x', 'radius_y', 'omega', 'climb_rate', 'centre'):
            object.__setattr__(self, name, TRAJECTORY[name].check(getattr(self, name)))

    def sample(self, t: float) -> ReferencePoint:
        w = self.omega
        s, c = math.sin(w * t), math.cos(w * t)
        rx, ry, cz = self.radius_x, self.radius_y, self.climb_rate
        cx, cy, c0 = self.centre
        return ReferencePoint(
            np.array((cx + rx * s, cy + ry * c, c0 + cz * t)),
            np.array((rx * w * c, -ry * w * s, cz)),
            np.array((-rx * w * w * s, -ry * w * w * c, 0.0)))


def Circle(radius: float = 1.0, omega: float = 1.0,  # noqa: N802 - a trajectory constructor
           centre: tuple = (0.0, 0.0, 0.0)) -> Helix:
    """Level circle of ``radius`` (m) about ``centre`` at ``omega`` (rad/s): a flat helix."""
    radius = TRAJECTORY['radius'].check(radius)
    return Helix(radius, radius, omega, 0.0, centre)


@dataclass(frozen=True)
class Hover(Trajectory):
    """A fixed setpoint ``position`` (m): zero velocity and acceleration."""

    position: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, 'position', TRAJECTORY['centre'].check(self.position))

    def sample(self, t: float) -> ReferencePoint:
        return ReferencePoint(np.array(self.position))


@dataclass(frozen=True)
class Blend(Trajectory):
    """
    ``old`` until ``at`` (s), then a minimum-jerk blend into ``new``, then ``new``.

        b_d(t) = b_old(t) + s(τ) (b_new(t) - b_old(t)),   s(τ) = 10τ³ - 15τ⁴ + 6τ⁵,
        τ = (t - at)/T

    with v_d, a_d its exact derivatives, so a setpoint moved (a hover's centre, a new
    trajectory) is never a jump of the reference (issue 18, part 3). T is the shortest that
    keeps the blend's extra acceleration below ``max_acceleration`` (m/s²) and its jerk below
    ``max_jerk`` (m/s³) for the gap D = ‖b_new − b_old‖ and its rate ΔV at ``at``:
    5.77·D/T² + 4.62·ΔV/T ≤ a_max and 60·D/T³ ≤ j_max (the peaks of s'' D, of
    2 s' ΔV + s'' ΔV (t − at) for a gap that grows at ΔV, and of s''' D). For two setpoints it
    is an autopilot's smoothed step, rest to rest; for two lines, a rounded corner.
    """

    old: Trajectory
    new: Trajectory
    at: float
    max_acceleration: float = 3.0
    max_jerk: float = 10.0

    def __post_init__(self):
        # T once: a sample must not sample the two trajectories at `at` again (Waypoints
        # nests one Blend a corner, and desired_path samples 1000 points)
        object.__setattr__(self, 'duration', self._shortest())

    def _shortest(self) -> float:
        """T, s: the shortest blend within both limits."""
        a, b = self.old.sample(self.at), self.new.sample(self.at)
        gap = float(np.linalg.norm(b.position - a.position))
        rate = 4.62 * float(np.linalg.norm(b.velocity - a.velocity))
        # the smallest T with 5.77 D/T² + 4.62 ΔV/T ≤ a_max: a quadratic in T
        accel = (rate + math.sqrt(rate * rate + 4.0 * self.max_acceleration * 5.7735 * gap)
                 ) / (2.0 * self.max_acceleration)
        return max(accel, (60.0 * gap / self.max_jerk) ** (1.0 / 3.0))

    def sample(self, t: float) -> ReferencePoint:
        T = self.duration
        if t <= self.at or T <= 0.0 or t >= self.at + T:
            return (self.old if t <= self.at else self.new).sample(t)
        a, b = self.old.sample(t), self.new.sample(t)
        tau = (t - self.at) / T
        s = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        ds = 30.0 * tau * tau * (1.0 - tau) ** 2 / T
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / T ** 2
        dp, dv = b.position - a.position, b.velocity - a.velocity
        return ReferencePoint(a.position + s * dp, a.velocity + s * dv + ds * dp,
                              a.acceleration + s * (b.acceleration - a.acceleration)
                              + 2.0 * ds * dv + dds * dp)


@dataclass(frozen=True)
class Line(Trajectory):
    """``start`` (m) at ``at`` (s), moving at the constant ``velocity`` (m/s), at any t."""

    start: np.ndarray
    velocity: np.ndarray
    at: float = 0.0

    def sample(self, t: float) -> ReferencePoint:
        return ReferencePoint(self.start + (t - self.at) * self.velocity, self.velocity)


def Waypoints(points, speed: float = 0.5, max_acceleration: float = 3.0,  # noqa: N802
              max_jerk: float = 10.0) -> Trajectory:
    """
    Straight lines through ``points`` ((n, 3), m) at ``speed`` (m/s), then a hover at the last.

    A reference with corners: each corner is a :class:`Blend` of the line before into the one
    after from the time the corner is reached (it rounds the corner, within the limits as long
    as each line lasts at least its corner's blend; blends that overlap add up); with
    ``max_acceleration`` 0 the corners are sharp, the velocity jumps there.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    trajectory, t = Hover(tuple(points[0])), 0.0
    for a, b in zip(points, points[1:]):
        length = float(np.linalg.norm(b - a))
        if length == 0.0:
            continue
        line = Line(a, (b - a) * (speed / length), t)
        trajectory = changed(trajectory, line, t, max_acceleration, max_jerk)
        t += length / speed
    return changed(trajectory, Hover(tuple(points[-1])), t, max_acceleration, max_jerk)


def changed(old: Trajectory, new: Trajectory, at: float, max_acceleration: float,
            max_jerk: float) -> Trajectory:
    """``old`` until ``at`` (s), then ``new``: blended within the limits, or at once with 0."""
    if max_acceleration > 0.0:
        return Blend(old, new, at, max_acceleration, max_jerk)
    return Switch(old, new, at)


@dataclass(frozen=True)
class Switch(Trajectory):
    """``old`` before ``at`` (s), ``new`` from it: a sharp change."""

    old: Trajectory
    new: Trajectory
    at: float

    def sample(self, t: float) -> ReferencePoint:
        return (self.old if t < self.at else self.new).sample(t)


def trajectory_from(settings) -> Trajectory:
    """Return the trajectory that a ``TrajectorySettings`` describes (``type`` picks it)."""
    if settings.type == 'hover':
        return Hover(settings.centre)
    if settings.type == 'waypoints':
        return Waypoints(settings.waypoints, settings.speed, settings.max_acceleration,
                         settings.max_jerk)
    if settings.type == 'circle':
        return Circle(settings.radius, settings.omega, settings.centre)
    return Helix(settings.radius_x, settings.radius_y, settings.omega, settings.climb_rate,
                 settings.centre)


def hermite(t: float, t0: float, t1: float, p0: ReferencePoint, p1: ReferencePoint
            ) -> ReferencePoint:
    """
    Sample at t the quintic Hermite segment through p0 at t0 and p1 at t1 (s).

    It matches position, velocity and acceleration at both ends, so it is exact for
    polynomials up to degree 5 and, for a smooth b_d, off by O(h⁶) between points h apart
    (the paper's helix at h = 0.01 s: below 1e-12 m). At t = t0 or t1 it returns that point
    itself, bit for bit.
    """
    if t == t0:
        return p0
    if t == t1:
        return p1
    h = t1 - t0
    s = (t - t0) / h
    s2, s3, s4, s5 = s * s, s ** 3, s ** 4, s ** 5
    b = (1 - 10 * s3 + 15 * s4 - 6 * s5, s - 6 * s3 + 8 * s4 - 3 * s5,
         0.5 * (s2 - 3 * s3 + 3 * s4 - s5), 10 * s3 - 15 * s4 + 6 * s5,
         -4 * s3 + 7 * s4 - 3 * s5, 0.5 * (s3 - 2 * s4 + s5))
    d = (-30 * s2 + 60 * s3 - 30 * s4, 1 - 18 * s2 + 32 * s3 - 15 * s4,
         0.5 * (2 * s - 9 * s2 + 12 * s3 - 5 * s4), 30 * s2 - 60 * s3 + 30 * s4,
         -12 * s2 + 28 * s3 - 15 * s4, 0.5 * (3 * s2 - 8 * s3 + 5 * s4))
    dd = (-60 * s + 180 * s2 - 120 * s3, -36 * s + 96 * s2 - 60 * s3,
          0.5 * (2 - 18 * s + 36 * s2 - 20 * s3), 60 * s - 180 * s2 + 120 * s3,
          -24 * s + 84 * s2 - 60 * s3, 0.5 * (6 * s - 24 * s2 + 20 * s3))
    q0, v0, a0 = p0.position, p0.velocity, p0.acceleration
    q1, v1, a1 = p1.position, p1.velocity, p1.acceleration
    return ReferencePoint(
        b[0] * q0 + b[1] * h * v0 + b[2] * h * h * a0 + b[3] * q1 + b[4] * h * v1
        + b[5] * h * h * a1,
        (d[0] * q0 + d[3] * q1) / h + d[1] * v0 + d[4] * v1 + h * (d[2] * a0 + d[5] * a1),
        (dd[0] * q0 + dd[3] * q1) / (h * h) + (dd[1] * v0 + dd[4] * v1) / h + dd[2] * a0
        + dd[5] * a1)


class ReferenceTrack:
    """
    Reference points received with their times (integer ns), sampled at any time.

    A point is returned as it came when a time falls on it (so a reference on the
    controller's own grid gives the exact preview the paper's law needs); between two points
    the quintic :func:`hermite` segment is sampled, but only between two points that came one
    after the other in one message: between the last point of one message and the first of
    another (a window on another clock, far ahead) nothing is held. A new message replaces
    the points held over the span it covers (a switched trajectory takes effect at once). At
    most ``capacity`` points are held, the farthest ahead dropped first.
    """

    def __init__(self, capacity: int = 10_000):
        self.capacity = capacity
        self.times: list[int] = []
        self.points: dict[int, ReferencePoint] = {}
        self.follows: dict[int, int] = {}   # t -> the next t of the same message

    def add(self, points: dict[int, ReferencePoint]) -> None:
        """Hold ``points`` ({t_ns: point}), replacing those held within their span."""
        if not points:
            return
        ordered = sorted(points)
        first, last = ordered[0], ordered[-1]
        kept = [t for t in self.times if t < first or t > last]
        for t in self.times:
            if first <= t <= last:
                self._drop(t)
        self.points.update(points)
        self.follows.update(zip(ordered, ordered[1:]))
        self.times = sorted(kept + ordered)
        for t in self.times[self.capacity:]:
            self._drop(t)
        del self.times[self.capacity:]

    def _drop(self, t: int) -> None:
        del self.points[t]
        self.follows.pop(t, None)

    def sample(self, t: int) -> ReferencePoint | None:
        """b_d, v_d, a_d at t (ns), or None outside the span held."""
        point = self.points.get(t)
        if point is not None:
            return point
        i = bisect.bisect(self.times, t)
        if i == 0 or i == len(self.times):
            return None
        t0, t1 = self.times[i - 1], self.times[i]
        if self.follows.get(t0) != t1:          # not one segment of one message
            return None
        return hermite(t * 1e-9, t0 * 1e-9, t1 * 1e-9, self.points[t0], self.points[t1])

    def window(self, t: int, dt_ns: int, n: int) -> Preview | None:
        """Return the points at t, t + Δt, ..., t + (n-1)Δt (ns), or None while one is not held."""
        preview = tuple(self.sample(t + i * dt_ns) for i in range(n))
        return None if any(p is None for p in preview) else preview

    def forget_before(self, t: int) -> None:
        """Drop the points no sample at or after t (ns) needs: all before the last one ≤ t."""
        i = bisect.bisect(self.times, t) - 1
        if i > 0:
            for old in self.times[:i]:
                self._drop(old)
            del self.times[:i]

    def span(self) -> tuple[int, int] | None:
        """(first, last) time held, ns, or None when empty."""
        return (self.times[0], self.times[-1]) if self.times else None

    def clear(self) -> None:
        self.times.clear()
        self.points.clear()
        self.follows.clear()
