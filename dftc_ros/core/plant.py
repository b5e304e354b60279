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
The translational LGVI plant: b_{k+1} = b_k + Δt v_k, m v_{k+1} = m v_k + Δt (m g + F_k).

This is the discrete model of eq. (4) (refs. [11], [18] of the paper), with an optional
disturbance force added to F_k: constant plus a sinusoid, world frame, N. States are arrays
of shape (..., 3), one vehicle or N.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from dftc_ros.core.model import check_vector, State, VehicleModel
import numpy as np


@dataclass(frozen=True, eq=False)
class Disturbance:
    """d(t) = constant + amplitude · sin(2π·frequency·t), N, world frame."""

    constant: np.ndarray = (0.0, 0.0, 0.0)
    amplitude: np.ndarray = (0.0, 0.0, 0.0)
    frequency: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, 'constant', check_vector('disturbance_force', self.constant))
        object.__setattr__(self, 'amplitude',
                           check_vector('disturbance_amplitude', self.amplitude))

    @property
    def acts(self) -> bool:
        """Whether any disturbance acts: False when d(t) is zero at every t."""
        return bool(np.any(self.constant) or np.any(self.amplitude))

    def at(self, t: float) -> np.ndarray:
        """Return the disturbance force at time t (s)."""
        return self.constant + self.amplitude * math.sin(2.0 * math.pi * self.frequency * t)


class LGVIPlant:
    """Steps the translational LGVI model of eq. (4); holds no state of its own."""

    def __init__(self, model: VehicleModel, disturbance: Disturbance | None = None):
        self.model = model
        self.disturbance = disturbance or Disturbance()
        self._m = np.asarray(model.mass)[..., None]

    def advance(self, position: np.ndarray, velocity: np.ndarray, force: np.ndarray,
                t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(b_{k+1}, v_{k+1}) from b_k, v_k and F_k (N) at t_k = ``t``, unchecked arrays."""
        dt, g = self.model.dt, self.model.gravity
        if self.disturbance.acts:
            force = force + self.disturbance.at(t)
        return position + dt * velocity, velocity + dt * (g + force / self._m)

    def step(self, state: State, force, t: float = 0.0) -> State:
        """Return the state at t_{k+1} from the state at t_k = ``t`` and F_k (N), checked."""
        return State(*self.advance(state.position, state.velocity,
                                   np.asarray(force, dtype=float), t))


def plant_from(settings) -> tuple[LGVIPlant, State]:
    """Return the LGVI plant and initial state of a ``PlantSettings``."""
    disturbance = Disturbance(settings.disturbance_force, settings.disturbance_amplitude,
                              settings.disturbance_frequency)
    model = VehicleModel(settings.mass, settings.dt, settings.gravity)
    return (LGVIPlant(model, disturbance),
            State(settings.initial_position, settings.initial_velocity))
