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
The vehicle model of eq. (4): mass, sampling period, gravity; states and gain matrices.

Force convention (docs/model.md): ``F`` is the world-frame control force on the vehicle,
``m v' = m g + F``. The paper writes ``m v' = m g e3 - φ``, i.e. ``F = -φ`` with gravity
``+g e3``; setting ``gravity = (0, 0, +9.81)`` gives the paper's form by parameters alone.

Vectors are numpy arrays of shape (..., 3): one vehicle is shape (3,), N vehicles (N, 3),
and every function of the core takes either.
"""

from __future__ import annotations

from dataclasses import dataclass

from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.params import DT, GRAVITY, MASS
import numpy as np

#: A state component beyond this (m, m/s) is a vehicle lost, not a vehicle flying.
STATE_LIMIT = 1e6
_LARGEST = float(np.finfo(float).max)


@dataclass(frozen=True, eq=False)
class VehicleModel:
    """
    Point-mass translational model shared by the laws and the LGVI plant.

    Attributes
    ----------
    mass : float or numpy.ndarray of shape (N,)
        m, kg, > 0; an array gives each of N vehicles its own mass.
    dt : float
        Δt, s, > 0: the sampling period of eq. (4).
    gravity : numpy.ndarray, shape (3,)
        g, m/s², world frame. ENU (REP-103) default ``(0, 0, -9.81)``.

    """

    mass: float = MASS.default
    dt: float = DT.default
    gravity: np.ndarray = GRAVITY.default

    def __post_init__(self):
        object.__setattr__(self, 'mass', MASS.check_each(self.mass))
        object.__setattr__(self, 'dt', DT.check(self.dt))
        object.__setattr__(self, 'gravity', np.array(GRAVITY.check(tuple(self.gravity))))

    def acceleration(self, force) -> np.ndarray:
        """Return the kinematic acceleration a = F/m + g (m/s²) that the force F (N) gives."""
        return np.asarray(force) / np.asarray(self.mass)[..., None] + self.gravity

    def predict(self, position, velocity, force, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """
        (b, v) after ``tau`` s under the constant force F (N): the continuous model, exact.

        b(t + τ) = b + v τ + ½ (g + F/m) τ², v(t + τ) = v + (g + F/m) τ. At τ = 0 it returns
        the state as it is, bit for bit.
        """
        position, velocity = np.asarray(position), np.asarray(velocity)
        if tau == 0.0:
            return position, velocity
        a = self.acceleration(force)
        return position + tau * velocity + (0.5 * tau * tau) * a, velocity + tau * a

    @property
    def hover_force(self) -> np.ndarray:
        """F that balances gravity, ``-m g``, N, shape (..., 3)."""
        return -np.asarray(self.mass)[..., None] * self.gravity


def gain_matrix(name: str, value) -> np.ndarray:
    """
    Return a gain given as 1, 3 or 9 numbers (or 3×3 nested) as an SPD matrix of shape (3, 3).

    Raises
    ------
    InvalidParameterError
        If the length is wrong, a value is not finite, or the matrix is not symmetric
        positive definite.

    """
    try:
        flat = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidParameterError(f'gain {name} must be numbers, got {value!r}') from None
    if not np.isfinite(flat).all():
        raise InvalidParameterError(f'gain {name} must be finite, got {flat.tolist()}')
    if flat.size == 1:
        matrix = np.diag(np.repeat(flat, 3))
    elif flat.size == 3:
        matrix = np.diag(flat)
    elif flat.size == 9:
        matrix = flat.reshape(3, 3)
    else:
        raise InvalidParameterError(
            f'gain {name} needs 1, 3 or 9 values (scalar, diagonal, 3x3), got {flat.size}')
    scale = float(np.abs(matrix).max()) or 1.0
    entries = matrix.reshape(-1).tolist()
    if float(np.abs(matrix - matrix.T).max()) > 1e-12 * scale:
        raise InvalidParameterError(f'gain {name} must be symmetric, got {entries}')
    # Sylvester's criterion: all leading principal minors positive.
    minors = [float(np.linalg.det(matrix[:n, :n])) for n in (1, 2, 3)]
    if not all(m > 0.0 for m in minors):
        raise InvalidParameterError(
            f'gain {name} must be positive definite, got {entries} '
            f'(leading minors {", ".join(f"{m:g}" for m in minors)})')
    return matrix


def check_vector(name: str, value, limit: float = STATE_LIMIT) -> np.ndarray:
    """``value`` as a float array of shape (..., 3), or raise naming it if non-finite or absurd."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidStateError(f'{name} must be 3 numbers, got {value!r}') from None
    if array.shape[-1:] != (3,):
        raise InvalidStateError(f'{name} must be 3 numbers, got {value!r}')
    # the quick yes: within the limit (never so for NaN, nor for inf: the bound is finite)
    bound = min(limit, _LARGEST)
    if array.ndim == 1:     # one vector (each odometry, each reference point): in floats
        x, y, z = array.tolist()
        if abs(x) <= bound and abs(y) <= bound and abs(z) <= bound:
            return array
    elif np.abs(array).max(initial=0.0) <= bound:                     # NaN's max is NaN
        return array
    if not np.isfinite(array).all():
        raise InvalidStateError(f'{name} is not finite: {_shown(array)}')
    if np.abs(array).max() > limit:
        raise InvalidStateError(f'{name} = {_shown(array, "g")} exceeds the limit {limit:g}')
    return array


def _shown(array: np.ndarray, spec: str = '') -> str:
    """Show a vector as '(x, y, z)' (the first offending row of several)."""
    if array.ndim > 1:
        bad = ~np.isfinite(array).all(-1) | (np.abs(array) > STATE_LIMIT).any(-1)
        array = array.reshape(-1, 3)[int(np.argmax(bad.reshape(-1)))]
    return '(' + ', '.join(format(float(x), spec) if spec else repr(float(x))
                           for x in array) + ')'


@dataclass(frozen=True, eq=False)
class State:
    """
    Translational state at t_k: position b_k (m) and velocity v_k (m/s), world frame.

    Arrays of shape (3,) for one vehicle or (N, 3) for N, finite and within ``STATE_LIMIT``.
    """

    position: np.ndarray
    velocity: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, 'position', check_vector('position', self.position))
        object.__setattr__(self, 'velocity', check_vector('velocity', self.velocity))

    def __eq__(self, other) -> bool:
        return (isinstance(other, State) and np.array_equal(self.position, other.position)
                and np.array_equal(self.velocity, other.velocity))

    __hash__ = None


def norm(x: np.ndarray) -> np.ndarray:
    """‖x‖ over the last axis, written out (same rounding for one vehicle and for N)."""
    return np.sqrt(dot(x, x))


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """aᵀb over the last axis of two (..., 3) arrays, summed in the order x, y, z."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]
