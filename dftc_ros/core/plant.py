"""The translational LGVI plant: b_{k+1} = b_k + Δt v_k, m v_{k+1} = m v_k + Δt (m g + F_k).

This is the discrete model of eq. (4) (refs. [11], [18] of the paper), with an optional
disturbance force added to F_k: constant plus a sinusoid, world frame, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from dftc_ros.core.model import State, Vector, VehicleModel, check_vector


@dataclass(frozen=True)
class Disturbance:
    """d(t) = constant + amplitude · sin(2π·frequency·t), N, world frame."""

    constant: Vector = (0.0, 0.0, 0.0)
    amplitude: Vector = (0.0, 0.0, 0.0)
    frequency: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, 'constant', check_vector('disturbance_force', self.constant))
        object.__setattr__(self, 'amplitude',
                           check_vector('disturbance_amplitude', self.amplitude))

    def at(self, t: float) -> Vector:
        """The disturbance force at time t (s)."""
        s = math.sin(2.0 * math.pi * self.frequency * t)
        c, a = self.constant, self.amplitude
        return (c[0] + a[0] * s, c[1] + a[1] * s, c[2] + a[2] * s)


class LGVIPlant:
    """Steps the translational LGVI model; holds no state of its own."""

    def __init__(self, model: VehicleModel, disturbance: Disturbance | None = None):
        self.model = model
        self.disturbance = disturbance or Disturbance()

    def step(self, state: State, force: Vector, t: float = 0.0) -> State:
        """Return the state at t_{k+1} from the state at t_k = ``t`` and the force F_k (N)."""
        dt, m, g = self.model.dt, self.model.mass, self.model.gravity
        b, v = state.position, state.velocity
        fx, fy, fz = force
        d = self.disturbance.at(t)
        fx, fy, fz = fx + d[0], fy + d[1], fz + d[2]
        position = (b[0] + dt * v[0], b[1] + dt * v[1], b[2] + dt * v[2])
        velocity = (v[0] + dt * (g[0] + fx / m), v[1] + dt * (g[1] + fy / m),
                    v[2] + dt * (g[2] + fz / m))
        return State(position, velocity)
