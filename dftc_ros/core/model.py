"""The vehicle model of eq. (4): mass, sampling period, gravity, and the gain matrices.

Force convention (docs/model.md): ``F`` is the world-frame control force on the vehicle,
``m v' = m g + F``. The paper writes ``m v' = m g e3 - φ``, i.e. ``F = -φ`` with gravity
``+g e3``; setting ``gravity = (0, 0, +9.81)`` gives the paper's form by parameters alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.params import DT, GRAVITY, MASS

Vector = tuple[float, float, float]
Matrix = tuple[float, float, float, float, float, float, float, float, float]


@dataclass(frozen=True)
class VehicleModel:
    """Point-mass translational model shared by the laws and the LGVI plant.

    Attributes
    ----------
    mass : float
        m, kg, > 0.
    dt : float
        Δt, s, > 0: the sampling period of eq. (4).
    gravity : tuple of 3 float
        g, m/s², world frame. ENU (REP-103) default ``(0, 0, -9.81)``.
    """

    mass: float = MASS.default
    dt: float = DT.default
    gravity: Vector = GRAVITY.default

    def __post_init__(self):
        object.__setattr__(self, 'mass', MASS.check(self.mass))
        object.__setattr__(self, 'dt', DT.check(self.dt))
        object.__setattr__(self, 'gravity', GRAVITY.check(self.gravity))

    @property
    def hover_force(self) -> Vector:
        """F that balances gravity, ``-m g``, N."""
        m = self.mass
        return (-m * self.gravity[0], -m * self.gravity[1], -m * self.gravity[2])


def gain_matrix(name: str, value) -> Matrix:
    """Turn a gain given as 1, 3 or 9 numbers (or a 3×3 nested list) into a row-major SPD matrix.

    Raises
    ------
    InvalidParameterError
        If the length is wrong, a value is not finite, or the matrix is not symmetric
        positive definite.
    """
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value,)
    try:
        flat = [float(x) for row in value for x in (row if hasattr(row, '__len__') else (row,))]
    except (TypeError, ValueError):
        raise InvalidParameterError(f'gain {name} must be numbers, got {value!r}') from None
    if not all(math.isfinite(x) for x in flat):
        raise InvalidParameterError(f'gain {name} must be finite, got {flat}')
    if len(flat) == 1:
        flat = [flat[0], 0.0, 0.0, 0.0, flat[0], 0.0, 0.0, 0.0, flat[0]]
    elif len(flat) == 3:
        flat = [flat[0], 0.0, 0.0, 0.0, flat[1], 0.0, 0.0, 0.0, flat[2]]
    elif len(flat) != 9:
        raise InvalidParameterError(
            f'gain {name} needs 1, 3 or 9 values (scalar, diagonal, 3x3), got {len(flat)}')
    a, b, c, d, e, f, g, h, i = flat
    scale = max(abs(x) for x in flat) or 1.0
    if max(abs(b - d), abs(c - g), abs(f - h)) > 1e-12 * scale:
        raise InvalidParameterError(f'gain {name} must be symmetric, got {flat}')
    # Sylvester's criterion: all leading principal minors positive.
    minors = (a, a * e - b * d, a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g))
    if not all(m > 0.0 for m in minors):
        raise InvalidParameterError(
            f'gain {name} must be positive definite, got {flat} '
            f'(leading minors {", ".join(f"{m:g}" for m in minors)})')
    return tuple(flat)


def check_vector(name: str, value, limit: float = 1e6) -> Vector:
    """Return ``value`` as a 3-tuple of floats, or raise naming it if non-finite or absurd."""
    try:
        x, y, z = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidStateError(f'{name} must be 3 numbers, got {value!r}') from None
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise InvalidStateError(f'{name} is not finite: ({x}, {y}, {z})')
    if max(abs(x), abs(y), abs(z)) > limit:
        raise InvalidStateError(f'{name} = ({x:g}, {y:g}, {z:g}) exceeds the limit {limit:g}')
    return (x, y, z)


@dataclass(frozen=True)
class State:
    """Translational state at t_k: position b_k (m) and velocity v_k (m/s), world frame."""

    position: Vector
    velocity: Vector

    def __post_init__(self):
        object.__setattr__(self, 'position', check_vector('position', self.position))
        object.__setattr__(self, 'velocity', check_vector('velocity', self.velocity))
