"""Desired trajectories b_d(t), their preview on the Δt grid, and the buffer of received points.

Each trajectory gives position (m), velocity (m/s) and acceleration (m/s²) in the world frame
at a time t (s). ``preview(k, dt, n)`` samples t_k, t_{k+1}, ..., t_{k+n-1} with
``t_j = j·dt`` (computed from the index, never accumulated, so every consumer sees the same
floats).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.params import TRAJECTORY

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


def trajectory_from(settings) -> Trajectory:
    """The trajectory that a ``TrajectorySettings`` describes (``type`` picks it)."""
    if settings.type == 'hover':
        return Hover(settings.centre)
    if settings.type == 'circle':
        return Circle(settings.radius, settings.omega, settings.centre)
    return Helix(settings.radius_x, settings.radius_y, settings.omega, settings.climb_rate,
                 settings.centre)


class PreviewBuffer:
    """The reference points a controller has received, by sample index k.

    Points behind the loop are forgotten (:meth:`forget_before`); at most ``capacity``
    points are held, the farthest ahead dropped first, so a huge reference cannot exhaust
    the memory of the node.
    """

    def __init__(self, capacity: int = 10_000):
        self.capacity = capacity
        self.points: dict[int, ReferencePoint] = {}

    def add(self, points: dict[int, ReferencePoint]) -> None:
        """Hold ``points`` ({k: point}); a point for a k already held replaces it."""
        self.points.update(points)
        if len(self.points) > self.capacity:
            for k in sorted(self.points)[self.capacity:]:
                del self.points[k]

    def window(self, k: int, n: int) -> Preview | None:
        """The points at k ... k+n-1, or None while one of them is missing."""
        try:
            return tuple(self.points[j] for j in range(k, k + n))
        except KeyError:
            return None

    def forget_before(self, k: int) -> None:
        """Drop the points of samples before k."""
        for j in [j for j in self.points if j < k]:
            del self.points[j]

    def last(self) -> int | None:
        """The last k held, or None when empty."""
        return max(self.points) if self.points else None

    def clear(self) -> None:
        self.points.clear()
