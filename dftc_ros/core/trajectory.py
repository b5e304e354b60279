"""Desired trajectories b_d(t) sampled on the Δt grid, with the preview the discrete law needs.

Each trajectory gives position (m), velocity (m/s) and acceleration (m/s²) in the world frame
at a time t (s). ``preview(k, dt, n)`` samples t_k, t_{k+1}, ..., t_{k+n-1} with
``t_j = j·dt`` (computed from the index, never accumulated, so every consumer sees the same
floats).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dftc_ros.core.errors import InvalidParameterError, PreviewError
from dftc_ros.core.model import Vector, check_vector
from dftc_ros.core.params import TRAJECTORY


@dataclass(frozen=True)
class ReferencePoint:
    """b_d, v_d, a_d at one instant, world frame (m, m/s, m/s²)."""

    position: Vector
    velocity: Vector
    acceleration: Vector


@dataclass(frozen=True)
class Preview:
    """Reference points at t_k, t_{k+1}, ... on the grid of step ``dt`` (s).

    The discrete law needs three points (b^d_k, b^d_{k+1}, b^d_{k+2}); the sampled continuous
    law needs one (b_d, v_d, a_d at t_k).
    """

    points: tuple[ReferencePoint, ...]
    dt: float

    def require(self, n: int) -> None:
        """Raise :class:`PreviewError` unless at least ``n`` points are present."""
        if len(self.points) < n:
            raise PreviewError(
                f'preview has {len(self.points)} points; this law needs {n} '
                f'(t_k ... t_{{k+{n - 1}}})')


class Trajectory:
    """Interface: ``sample(t) -> ReferencePoint`` and ``preview(k, dt, n) -> Preview``."""

    def sample(self, t: float) -> ReferencePoint:  # pragma: no cover - interface
        raise NotImplementedError

    def preview(self, k: int, dt: float, n: int = 3) -> Preview:
        """Sample the ``n`` grid points t_k ... t_{k+n-1}, t_j = j·dt."""
        if not dt > 0.0:
            raise InvalidParameterError(f'preview dt must be positive, got {dt!r}')
        return Preview(tuple(self.sample((k + i) * dt) for i in range(n)), dt)


@dataclass(frozen=True)
class Helix(Trajectory):
    """The paper's helix: x = c_x + r_x sin ωt, y = c_y + r_y cos ωt, z = c_z + c t (Sec. V)."""

    radius_x: float = 0.4
    radius_y: float = 0.6
    omega: float = math.pi
    climb_rate: float = 0.4
    centre: Vector = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ('radius_x', 'radius_y', 'omega', 'climb_rate'):
            object.__setattr__(self, name, TRAJECTORY[name].check(getattr(self, name)))
        object.__setattr__(self, 'centre', TRAJECTORY['centre'].check(self.centre))

    def sample(self, t: float) -> ReferencePoint:
        w = self.omega
        s, c = math.sin(w * t), math.cos(w * t)
        rx, ry, cz = self.radius_x, self.radius_y, self.climb_rate
        cx, cy, c0 = self.centre
        return ReferencePoint(
            (cx + rx * s, cy + ry * c, c0 + cz * t),
            (rx * w * c, -ry * w * s, cz),
            (-rx * w * w * s, -ry * w * w * c, 0.0))


def Circle(radius: float = 1.0, omega: float = 1.0,  # noqa: N802 - a trajectory constructor
           centre: Vector = (0.0, 0.0, 0.0)) -> Helix:
    """Level circle of ``radius`` (m) about ``centre`` at ``omega`` (rad/s): a flat helix."""
    radius = TRAJECTORY['radius'].check(radius)
    return Helix(radius, radius, omega, 0.0, centre)


@dataclass(frozen=True)
class Hover(Trajectory):
    """A fixed setpoint ``position`` (m): zero velocity and acceleration."""

    position: Vector = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, 'position', check_vector('hover position', self.position))

    def sample(self, t: float) -> ReferencePoint:
        return ReferencePoint(self.position, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def from_settings(values: dict) -> Trajectory:
    """Build the trajectory that a ``trajectory_publisher`` parameter set describes."""
    kind = TRAJECTORY['type'].check(values.get('type', 'helix'))
    centre = values.get('centre', TRAJECTORY['centre'].default)
    if kind == 'hover':
        return Hover(tuple(centre))
    omega = values.get('omega', TRAJECTORY['omega'].default)
    if kind == 'circle':
        return Circle(values.get('radius', TRAJECTORY['radius'].default), omega, centre)
    return Helix(values.get('radius_x', TRAJECTORY['radius_x'].default),
                 values.get('radius_y', TRAJECTORY['radius_y'].default), omega,
                 values.get('climb_rate', TRAJECTORY['climb_rate'].default), centre)


def grid_index(t: float, dt: float, tolerance: float = 1e-6) -> int:
    """Return k with t = k·dt, or raise :class:`PreviewError` if t is off the grid."""
    k = round(t / dt)
    if abs(t - k * dt) > tolerance * dt:
        raise PreviewError(f't = {t!r} s is not on the Δt = {dt!r} s grid')
    return k
