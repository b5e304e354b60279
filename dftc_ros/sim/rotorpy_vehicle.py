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

"""rotorpy_plant's vehicle: rotorpy's quadrotor of its settings, flown span by span."""

from __future__ import annotations

from dftc_ros.core.errors import InvalidStateError
from dftc_ros.sim.quadrotor import GRAVITY, Quadrotor, Wind
import numpy as np

#: m/s²: a thrust command cmd_acc = a - g shorter than this has no direction; rotorpy divides
#: by its norm (a zero one stops it on "Found zero norm quaternions").
LEAST_THRUST_COMMAND = 1e-6


class PlantVehicle:
    """
    rotorpy's quadrotor of a ``RotorpyPlantSettings``, at its initial state.

    Odometry is due at the first integration step at or after each multiple of
    1/``odom_rate``; ``last_odom_ns`` is the plant time of the odometry last published.
    A command rotorpy cannot fly (not finite, or a = g: no thrust, no direction) is refused:
    the last good one is flown instead (a = 0, hover, before any), and ``refusal`` says why
    until a good command comes.
    """

    def __init__(self, settings):
        wind = Wind(settings.wind, settings.wind_velocity, settings.wind_sigma,
                    settings.wind_altitude, settings.wind_seed)
        self.quad = Quadrotor(settings.vehicle, settings.step, wind, settings.t_final or 10.0,
                              settings.initial_position, settings.initial_velocity,
                              settings.aero)
        self.odom_period_ns = max(1, round(1e9 / settings.odom_rate))
        self.saturated = 0.0  # s with a rotor speed clipped, since t = 0
        self.last_odom_ns = None
        self.good, self.refusal = np.zeros(3), None

    def checked(self, acceleration, t: float) -> np.ndarray:
        """Return the command to fly for ``acceleration`` (m/s²) at t (s): it, or the last good."""
        a = np.asarray(acceleration, dtype=float)
        if not np.isfinite(a).all():
            why = 'is not finite'
        elif np.sqrt(np.sum((a - GRAVITY) ** 2)) < LEAST_THRUST_COMMAND:
            why = ('asks for no thrust (a = g, cmd_acc = 0: no direction for the attitude; '
                   'a controller that outputs F = 0, e.g. failsafe: zero)')
        else:
            self.good, self.refusal = a, None
            return a
        if self.refusal is None or why not in self.refusal:  # one message while it lasts
            self.refusal = (f'refusing commands since t = {t:.3f} s: a = {a.tolist()} m/s² '
                            f'{why}; flying {"the last good one" if self.good.any() else "hover"}'
                            f' a = {self.good.tolist()} m/s² instead')
        return self.good

    def fly(self, acceleration, start_ns: int, end_ns: int, publish) -> None:
        """
        Fly the acceleration setpoint (m/s², world frame) from ``start_ns`` to ``end_ns``.

        ``publish(ns)`` is called where odometry is due on the way.

        Raises
        ------
        InvalidStateError
            If the vehicle was lost: rotorpy failed, or its state is not finite.

        """
        span = end_ns - start_ns

        def on_step(i, n):
            ns = start_ns + span * i // n
            if ns // self.odom_period_ns > self.last_odom_ns // self.odom_period_ns:
                publish(ns)
        acceleration = self.checked(acceleration, start_ns * 1e-9)
        try:
            held = self.quad.hold(acceleration, span * 1e-9, on_step)
        except (ValueError, FloatingPointError) as error:
            raise InvalidStateError(f'the vehicle was lost at t = {start_ns * 1e-9:.3f} s: '
                                    f'{error}') from None
        self.saturated += held.time_saturated
        s = self.quad.state
        if not (np.isfinite(s.position).all() and np.isfinite(s.velocity).all()):
            raise InvalidStateError(f'the vehicle was lost at t = {end_ns * 1e-9:.3f} s: its '
                                    'state is not finite')
