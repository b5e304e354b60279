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
rotorpy's quadrotor as a second plant, and the controllers compared on it.

The plant is ``rotorpy.vehicles.multirotor.Multirotor`` (rotor speeds with a first-order
motor lag, rigid-body attitude, parasitic and rotor drag, translational lift) driven through
its ``cmd_acc`` control abstraction. rotorpy's world frame is z up with gravity
(0, 0, -9.81) (``Multirotor.weight``), which is the ENU default of this package, so no frame
change is needed. What ``cmd_acc`` means, read from rotorpy 3.0.0
(``Multirotor.get_cmd_motor_speeds``): it is the **mass-normalised thrust vector** F/m in
the world frame, not the vehicle's acceleration. rotorpy turns it into

- a collective thrust m·cmd_accᵀb3, the projection on the *current* body z axis b3 (so the
  thrust falls while the attitude lags), and
- a desired attitude whose b3 is along cmd_acc (yaw: b1 as close to world x as it can be),
  tracked by rotorpy's own attitude PD law (``kp_att``, ``kd_att`` of the vehicle's
  parameters), recomputed at every step of the integrator.

In this package's convention (``m v' = m g + F``, docs/model.md §2) F is the world-frame
force, so ``cmd_acc = F/m = a - g`` for an acceleration setpoint a = F/m + g;
:meth:`Quadrotor.hold` takes a and makes that conversion (a = 0 hovers).

Every controller here gives a world-frame acceleration setpoint a at its ticks t_k = kΔt,
held (zero-order hold) until t_{k+1}; the plant integrates with rotorpy's ``step`` (its
RK45) at steps of at most ``step`` s that divide Δt. The controllers read the true position
and velocity at t_k: an **idealised odometry** (no noise, no delay, no estimator). Every
flight is ``core.flight.fly_stream``'s, the one flight loop: the FTS laws in the controller
node's ``ControllerLoop``, the others in a :class:`ComparisonLoop`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import importlib.util
import math
import sys
import types

from dftc_ros.core.controller import Command as ControllerCommand
from dftc_ros.core.controller import ControllerLoop, Status
from dftc_ros.core.errors import InvalidParameterError, InvalidStateError
from dftc_ros.core.flight import fly_stream, PlantModel, Stream
from dftc_ros.core.laws import discrete_gains_of, law_from, LawOutput, Limits, max_thrust_of
from dftc_ros.core.model import norm, State
from dftc_ros.core.monitor import OK
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.core.simulate import Metrics
from dftc_ros.core.timing import dt_nanoseconds
from dftc_ros.core.trajectory import Blend, Helix, Hover, ReferencePoint, Trajectory
from dftc_ros.sim.extras import extra
import numpy as np

with extra('rotorpy'):  # optional: without it, one line says how to get it
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.crazyflie_params import quad_params as crazyflie
    from rotorpy.vehicles.hummingbird_params import quad_params as hummingbird
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import ConstantWind, NoWind

#: rotorpy's vehicles by name: its parameter dictionaries, as shipped.
VEHICLES = {'hummingbird': hummingbird, 'crazyflie': crazyflie}
#: Gravity of rotorpy's world frame, m/s² (``Multirotor.g`` along -z).
GRAVITY = np.array((0.0, 0.0, -9.81))
#: A run whose ‖b̃‖ (m) or speed (m/s) goes beyond these is stopped and marked diverged.
LOST_ERROR, LOST_SPEED = 5.0, 50.0
#: The step (s) on which a Dryden gust is drawn, whatever Δt is, so every run sees one gust.
WIND_STEP = 0.002


def _dryden_wind_class():
    """
    Rotorpy's ``DrydenWind`` (numpy), loaded without torch.

    ``rotorpy/wind/dryden_utils.py`` starts with ``import torch`` for its batched classes;
    its ``GustModelBase`` and ``DrydenWind`` use numpy only. The module is executed from
    rotorpy's own file under a private name, with an empty stand-in for ``torch`` in
    ``sys.modules`` during that import only (rotorpy's modules are not touched, and a real
    torch, if installed, is used as it is).
    """
    spec = importlib.util.find_spec('rotorpy.wind')
    path = spec.submodule_search_locations[0] + '/dryden_utils.py'
    module_spec = importlib.util.spec_from_file_location('_dftc_rotorpy_dryden', path)
    module = importlib.util.module_from_spec(module_spec)
    stand_in = 'torch' not in sys.modules and importlib.util.find_spec('torch') is None
    if stand_in:
        sys.modules['torch'] = types.ModuleType('torch')
    try:
        module_spec.loader.exec_module(module)
    finally:
        if stand_in:
            del sys.modules['torch']
    return module.DrydenWind


@dataclass(frozen=True)
class Wind:
    """
    Wind from rotorpy's models, world frame: none, constant, or Dryden gusts.

    Attributes
    ----------
    kind : str
        ``none``, ``constant`` (``ConstantWind(mean)``) or ``dryden`` (rotorpy's
        ``DrydenWind``: ``mean`` plus gusts of intensity ``sigma`` at ``altitude``).
    mean : tuple of 3 float
        Mean wind velocity, m/s.
    sigma : tuple of 3 float
        Dryden turbulence intensity per axis, m/s.
    altitude : float
        Dryden operating altitude, m (its length scales).
    seed : int
        Seed of the Dryden noise: the same seed, the same gust for every controller and Δt.

    """

    kind: str = 'none'
    mean: tuple = (0.0, 0.0, 0.0)
    sigma: tuple = (1.0, 1.0, 1.0)
    altitude: float = 2.0
    seed: int = 0

    def __post_init__(self):
        if self.kind not in ('none', 'constant', 'dryden'):
            raise InvalidParameterError(f"wind kind must be 'none', 'constant' or 'dryden', "
                                        f'got {self.kind!r}')

    def series(self, duration: float) -> np.ndarray:
        """Return the wind velocity (m/s) on the grid j·``WIND_STEP`` over [0, duration]."""
        return WindSeries(self).upto(int(math.ceil(duration / WIND_STEP)) + 2)


class WindSeries:
    """
    A :class:`Wind` drawn on the grid j·``WIND_STEP``, as far as it is asked for.

    rotorpy's Dryden model draws from numpy's global generator: each stretch is drawn with
    the generator set to where the last one left it (seeded with ``seed`` at the start) and
    the global generator put back as it was, so a series is the same however it is cut into
    stretches and whatever else uses numpy's generator meanwhile.
    """

    STRETCH = 500   # samples drawn at a time (1 s)
    KEEP = 2500     # samples kept behind the last one asked for by :meth:`at` (5 s)

    def __init__(self, wind: Wind):
        self.wind = wind
        self.values = np.zeros((0, 3))
        self.offset = 0  # index of values[0]: what lies far behind is dropped
        if wind.kind == 'dryden':
            saved = np.random.get_state()
            np.random.seed(wind.seed)
            self.gust = _dryden_wind_class()(*wind.mean, *wind.sigma, wind.altitude)
            self.state = np.random.get_state()
            np.random.set_state(saved)
        else:
            model = ConstantWind(*wind.mean) if wind.kind == 'constant' else NoWind()
            self.constant = np.asarray(model.update(0.0, np.zeros(3)), dtype=float)

    def upto(self, n: int) -> np.ndarray:
        """Return the first ``n`` samples, shape (n, 3), drawing those not drawn yet."""
        if self.offset:
            raise ValueError('upto() after at() dropped the start of the series')
        self.extend(n)
        return self.values[:n]

    def extend(self, n: int) -> None:
        """Draw the samples up to index n (exclusive) not drawn yet."""
        while self.offset + len(self.values) < n:
            count = max(n - self.offset - len(self.values), self.STRETCH)
            if self.wind.kind != 'dryden':
                more = np.tile(self.constant, (count, 1))
            else:
                saved = np.random.get_state()
                np.random.set_state(self.state)
                try:
                    more = np.array([self.gust.getWind(WIND_STEP) for _ in range(count)],
                                    dtype=float)
                    self.state = np.random.get_state()
                finally:
                    np.random.set_state(saved)
            self.values = np.concatenate((self.values, more))

    def at(self, t: float) -> np.ndarray:
        """
        Return the wind velocity at t, m/s (held over each ``WIND_STEP``).

        A constant wind is not stored; of a Dryden series, what lies more than ``KEEP``
        samples behind t is dropped, so a run without an end keeps its memory flat.
        """
        if self.wind.kind != 'dryden':
            return self.constant
        j = int(t / WIND_STEP + 1e-9)
        if j < self.offset:
            raise ValueError(f'the wind at t = {t:g} s was dropped (the series went on)')
        self.extend(j + 1)
        if j - self.offset > 2 * self.KEEP:
            drop = j - self.offset - self.KEEP
            self.values, self.offset = self.values[drop:].copy(), self.offset + drop
        return self.values[j - self.offset]


@dataclass(frozen=True, eq=False)
class QuadState:
    """
    The quadrotor at time t: what the plant knows of itself (world frame, rotorpy's).

    Attributes
    ----------
    t : float
        s.
    position, velocity : numpy.ndarray, shape (3,)
        m, m/s, world frame (z up).
    attitude : numpy.ndarray, shape (4,)
        Body-to-world quaternion (x, y, z, w), rotorpy's order.
    body_rates : numpy.ndarray, shape (3,)
        rad/s, body frame.
    rotor_speeds : numpy.ndarray, shape (4,)
        rad/s.

    """

    t: float
    position: np.ndarray
    velocity: np.ndarray
    attitude: np.ndarray
    body_rates: np.ndarray
    rotor_speeds: np.ndarray

    def as_rotorpy(self) -> dict:
        """Rotorpy's state dictionary (``x``, ``v``, ``q``, ``w``, ``rotor_speeds``)."""
        return {'x': self.position.copy(), 'v': self.velocity.copy(),
                'q': self.attitude.copy(), 'w': self.body_rates.copy(),
                'wind': np.zeros(3), 'rotor_speeds': self.rotor_speeds.copy()}

    @property
    def tilt(self) -> float:
        """Angle between the body z axis and world up, rad."""
        x, y = self.attitude[0], self.attitude[1]
        return math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))


@dataclass
class Hold:
    """What one zero-order-hold interval did: peak rotor thrust (N), time saturated (s)."""

    max_rotor_thrust: float
    time_saturated: float


class Quadrotor:
    """
    rotorpy's ``Multirotor`` on ``cmd_acc``, advanced by zero-order-hold intervals.

    Parameters
    ----------
    vehicle : str
        A key of ``VEHICLES`` (rotorpy's parameters as shipped).
    step : float
        Longest integration step, s (default 2 ms); an interval Δt is split into
        ceil(Δt/step) equal steps.
    wind : Wind, optional
        Wind model; no wind by default.
    duration : float
        How long the wind series must last, s.
    initial_position, initial_velocity : sequence of 3 float
        m, m/s, world frame; level attitude, rotors at the hover speed.
    aero : bool
        rotorpy's aerodynamic forces (drag, translational lift); on by default.

    """

    def __init__(self, vehicle: str = 'hummingbird', step: float = 0.002,
                 wind: Wind | None = None, duration: float = 10.0,
                 initial_position=(0.0, 0.0, 0.0), initial_velocity=(0.0, 0.0, 0.0),
                 aero: bool = True):
        if vehicle not in VEHICLES:
            raise InvalidParameterError(f'vehicle must be one of {", ".join(VEHICLES)}, '
                                        f'got {vehicle!r}')
        if not step > 0.0:
            raise InvalidParameterError(f'step must be a positive number of seconds, got '
                                        f'{step!r}')
        self.params = VEHICLES[vehicle]
        self.vehicle, self.step = vehicle, float(step)
        self.mass = float(self.params['mass'])
        k_eta, n = self.params['k_eta'], self.params['num_rotors']
        #: The largest collective thrust, N: every rotor at ``rotor_speed_max``.
        self.max_thrust = n * k_eta * self.params['rotor_speed_max'] ** 2
        hover_speed = math.sqrt(self.mass * -GRAVITY[2] / (n * k_eta))
        self._wind = WindSeries(wind or Wind())
        if self._wind.wind.kind == 'dryden':  # drawn up front: the same gust for every run
            self._wind.extend(int(math.ceil((duration + step) / WIND_STEP)) + 2)
        self._model = Multirotor(self.params, control_abstraction='cmd_acc', aero=aero)
        self._state = {'x': np.array(initial_position, dtype=float),
                       'v': np.array(initial_velocity, dtype=float),
                       'q': np.array((0.0, 0.0, 0.0, 1.0)), 'w': np.zeros(3),
                       'wind': self._wind.at(0.0).copy(),
                       'rotor_speeds': np.full(n, hover_speed)}
        self.t = 0.0

    @property
    def state(self) -> QuadState:
        s = self._state
        return QuadState(self.t, s['x'].copy(), s['v'].copy(), s['q'].copy(), s['w'].copy(),
                         s['rotor_speeds'].copy())

    def wind_at(self, t: float) -> np.ndarray:
        """Return the wind velocity at t, m/s (held over each ``WIND_STEP``)."""
        return self._wind.at(t)

    def hold(self, acceleration, duration: float, on_step=None, saturation: bool = True) -> Hold:
        """
        Fly the acceleration setpoint a (m/s², world frame) for ``duration`` s.

        rotorpy gets ``cmd_acc = a - g`` (F/m, see the module docstring). A step counts as
        saturated when a rotor speed that rotorpy's allocation asks for is outside
        [``rotor_speed_min``, ``rotor_speed_max``] (it clips them); ``saturation`` False
        skips that look (a quarter of the time of a step). ``on_step(i, n)``, if given, is
        called after each step i = 1 ... n (``state`` is then the state at its end).
        """
        control = {'cmd_acc': np.asarray(acceleration, dtype=float) - GRAVITY}
        n = max(1, int(math.ceil(duration / self.step - 1e-9)))
        h = duration / n
        # rotorpy's RK45 starts with the whole step (and shortens it if its error test fails)
        self._model.integrator_kwargs = {'method': 'RK45', 'first_step': h}
        lo, hi = self.params['rotor_speed_min'], self.params['rotor_speed_max']
        k_eta = self.params['k_eta']
        peak, saturated = 0.0, 0.0
        for i in range(n):
            self._state['wind'] = self.wind_at(self.t).copy()
            if saturation:
                wanted = self._model.get_cmd_motor_speeds(self._state, control)
                saturated += h * bool(np.any(wanted < lo) or np.any(wanted > hi))
            self._state = self._model.step(self._state, control, h)
            self.t += h
            peak = max(peak, float(k_eta * np.sum(self._state['rotor_speeds'] ** 2)))
            if on_step is not None:
                on_step(i + 1, n)
        return Hold(peak, saturated)


class QuadrotorPlant(PlantModel):
    """
    A :class:`Quadrotor` as a plant of ``core.flight.fly_stream``: world force in, state out.

    The force F (N) is held as the acceleration setpoint a = F/m + g (``Quadrotor.hold``),
    as ``rotorpy_plant`` with ``command: force`` takes it. The vehicle is lost beyond
    ``LOST_ERROR`` + 10 m from where it started (the plant does not know the reference, which
    may lie 10 m away), or ``LOST_ERROR`` from ``reference`` (a Trajectory) if given, or
    beyond ``LOST_SPEED`` m/s, or when rotorpy refuses. ``tilts`` holds the vehicle's tilt
    (rad) at the start and at the end of each hold.
    """

    def __init__(self, quad: Quadrotor, saturation: bool = False, reference=None):
        self.quad, self.saturation, self.reference = quad, saturation, reference
        self.start = quad.state.position
        self.idle_force = -quad.mass * GRAVITY       # a = 0, as rotorpy_plant before a command
        self.rotor_peak = self.time_saturated = 0.0  # of the holds (``saturation``: looked at)
        self.tilts = [quad.state.tilt]

    @property
    def state(self) -> State:
        s = self.quad.state
        return State(s.position, s.velocity)

    def hold(self, force, t, duration):
        try:
            held = self.quad.hold(np.asarray(force) / self.quad.mass + GRAVITY, duration,
                                  saturation=self.saturation)
        except ValueError as exc:         # rotorpy's own refusal (a zero-norm cmd_acc, ...)
            raise InvalidStateError(f't = {t:.3f} s: rotorpy failed: {exc}') from None
        s = self.quad.state
        self.rotor_peak = max(self.rotor_peak, held.max_rotor_thrust)
        self.time_saturated += held.time_saturated
        self.tilts.append(s.tilt)
        speed = float(norm(s.velocity))
        if self.reference is None:
            away, what = float(norm(s.position - self.start)), 'm from the start'
            lost = not away <= LOST_ERROR + 10.0
        else:      # at the tick's own t_k = kΔt, as the flight's desired (t + Δt: an ulp off)
            t_k = round(t / duration + 1.0) * duration
            away = float(norm(s.position - self.reference.sample(t_k).position))
            what, lost = 'm from the reference (‖b̃‖)', not away <= LOST_ERROR
        if lost or not speed <= LOST_SPEED:
            raise InvalidStateError(f't = {t + duration:.3f} s: {away:.3g} {what}, speed '
                                    f'{speed:.3g} m/s')


# --- trajectories --------------------------------------------------------------------------

@dataclass(frozen=True)
class StepHover(Trajectory):
    """Hover at ``before`` (m) until ``at`` (s), then at ``after``: a setpoint step."""

    before: tuple = (0.0, 0.0, 0.0)
    after: tuple = (1.0, 0.0, 0.5)
    at: float = 1.0

    def sample(self, t: float) -> ReferencePoint:
        return ReferencePoint(np.array(self.after if t >= self.at else self.before,
                                       dtype=float))


def ShapedStep(before=(0.0, 0.0, 0.0), after=(1.0, 0.0, 0.5), at=1.0,  # noqa: N802
               max_acceleration=3.0, max_jerk=10.0) -> Blend:
    """
    Return the step of :class:`StepHover` shaped: a ``core.trajectory.Blend`` of the two.

    A minimum-jerk path from ``before`` to ``after`` from ``at`` (s), its acceleration and
    jerk held to ``max_acceleration`` (m/s²) and ``max_jerk`` (m/s³), as
    ``trajectory_publisher`` blends a setpoint moved while running (issue 18, part 3).
    """
    return Blend(Hover(before), Hover(after), at, max_acceleration, max_jerk)


def flat_output(trajectory: Trajectory, t: float) -> dict:
    """
    Rotorpy's flat outputs of ``trajectory`` at t: x … x_ddddot (m, m/s … m/s⁴), yaw 0.

    Jerk and snap of a helix are analytic (-ω² times velocity and acceleration, in the
    plane); a setpoint has none.
    """
    point = trajectory.sample(t)
    jerk, snap = np.zeros(3), np.zeros(3)
    if isinstance(trajectory, Helix):
        w2 = trajectory.omega ** 2
        jerk = -w2 * (point.velocity - np.array((0.0, 0.0, trajectory.climb_rate)))
        snap = -w2 * point.acceleration
    return {'x': point.position, 'x_dot': point.velocity, 'x_ddot': point.acceleration,
            'x_dddot': jerk, 'x_ddddot': snap, 'yaw': 0.0, 'yaw_dot': 0.0}


# --- controllers ---------------------------------------------------------------------------

class Controller:
    """
    Interface: ``loop(dt, trajectory, plant)``, the loop ``core.flight.fly_stream`` flies.

    The FTS laws' is ``ControllerLoop``, the others' :class:`ComparisonLoop`, which calls
    ``start`` once and ``command(k, state)`` at each tick.

    ``plant`` is the :class:`QuadrotorPlant` flown (``plant.quad``: its ``mass``,
    ``max_thrust``, ``params``).
    """

    name = ''

    def loop(self, dt: float, trajectory: Trajectory, plant: QuadrotorPlant):
        return ComparisonLoop(self, dt, trajectory, plant)

    def start(self, dt: float, trajectory: Trajectory, vehicle: Quadrotor) -> None:
        self.dt, self.trajectory, self.mass = dt, trajectory, vehicle.mass

    def command(self, k: int, state: QuadState):  # pragma: no cover - interface
        """Return (a, saturated): the acceleration setpoint of tick k (m/s², world frame)."""
        raise NotImplementedError


class ComparisonLoop:
    """
    A comparison controller (SE3Control, the cascade) in the controller loop's place.

    It answers each odometry sample at once with ``controller.command`` on the vehicle's
    whole state (attitude, body rates and rotor speeds too, read from the plant, so a sample
    that arrives after the plant moved on is refused), F = m (a - g); no screening, no
    failsafe, its status OK. Its answers carry a ``LawOutput`` without a certificate (𝒱 NaN).
    """

    timer_mode = False
    status = Status(OK, 'tracking', 'tracking')

    def __init__(self, controller: Controller, dt: float, trajectory: Trajectory,
                 plant: QuadrotorPlant):
        self.controller, self.plant, self.trajectory = controller, plant, trajectory
        self.settings = ControllerSettings(dt=dt, mass=plant.quad.mass)
        self.dt_ns = dt_nanoseconds(dt)
        controller.start(dt, trajectory, plant.quad)

    def watch_period(self) -> int:
        return self.dt_ns

    def reference(self, frame_id, points, node_ns, steady_ns) -> list:
        return []          # it reads the trajectory itself

    def tick(self, node_ns, steady_ns) -> list:
        return []

    def watch(self, node_ns, steady_ns) -> list:
        return []

    def odometry(self, stamp, frame_id, state, node_ns, steady_ns) -> list:
        k = round(stamp / self.dt_ns)
        full = self.plant.quad.state
        if not (np.array_equal(full.position, state.position)
                and np.array_equal(full.velocity, state.velocity)):
            raise InvalidParameterError('a comparison controller reads the whole state of the '
                                        'vehicle now: fly it through an ideal Stream()')
        acceleration, saturated = self.controller.command(k, full)
        force = self.plant.quad.mass * (acceleration - GRAVITY)
        error = state.position - self.trajectory.sample(k * self.settings.dt).position
        nan = np.full(3, np.nan)
        output = LawOutput(force, error, nan, nan, np.nan, np.nan, np.nan, bool(saturated))
        return [ControllerCommand('law', stamp, force, acceleration, output)]


@dataclass(frozen=True)
class PerSecondGains:
    """
    FTS gains per second with κ scaled so that both loops keep their rate in seconds.

        β = beta_rate · Δt,        κ = kappa_rate · Δt^(3 - 2/p)        (Δt in s)

    β acts on b̃, whose size does not depend on Δt, so β ∝ Δt keeps its loop's rate
    (docs/model.md). κ acts on l_k = Δt·λ_k (λ_k in m/s, eq. 16): 𝓛 of eq. (30) compares κ
    with σ = (l_kᵀl_k)^(1-1/p) = Δt^(2-2/p) (λ_kᵀλ_k)^(1-1/p), so a κ ∝ Δt (the core's
    ``kappa_rate``) leaves the l-loop's rate growing as Δt^-(2-2/p) when Δt shrinks
    (×2.9 from 50 ms to 2 ms at p = 1.2). κ ∝ Δt^(3-2/p) keeps it. ``kappa_rate`` is in
    (m/s)^(2-2/p)/s; the paper's κ = 0.009 at Δt = 0.01 s, p = 1.2 is kappa_rate = 4.18.
    ``base`` holds the other settings (P, limits, ...). The rule is the core's
    ``beta_rate``/``kappa_rate`` (``core.laws.discrete_gains_of``, applied here).
    """

    beta_rate: float = 1.0
    kappa_rate: float = 0.009 / 0.01 ** (3.0 - 2.0 / 1.2)
    p: float = 1.2
    base: ControllerSettings = field(default_factory=ControllerSettings)
    #: κ ∝ Δt instead (the rule first tried, rejected by this study; docs/model.md)
    linear_kappa: bool = False

    def settings(self, dt: float) -> ControllerSettings:
        """Return the ``ControllerSettings`` (raw β, κ) of these gains at period Δt = ``dt``."""
        rates = self.base.changed({'dt': dt, 'p': self.p, 'beta_rate': self.beta_rate,
                                   'kappa_rate': 0.0 if self.linear_kappa else self.kappa_rate},
                                  running=False)
        beta, kappa = discrete_gains_of(rates)
        return rates.changed({'beta': beta, 'beta_rate': 0.0, 'kappa_rate': 0.0, 'kappa':
                              self.kappa_rate * dt if self.linear_kappa else kappa},
                             running=False)


class FTSController(Controller):
    """
    A law of ``core.laws`` (discrete or sampled continuous FTS) in the node's controller loop.

    ``settings`` is a ``ControllerSettings`` (its raw β, κ or its ``beta_rate``,
    ``kappa_rate``) or a :class:`PerSecondGains`. The run's Δt and mass replace those of
    the settings, rotorpy's gravity their gravity. With ``max_thrust`` 0 the law may ask
    for ``thrust_to_weight`` times the vehicle's weight, and never more than its largest
    collective thrust (the hummingbird's rotors give 10.2 × its weight). It flies as
    ``fts_controller`` does (``core.controller.ControllerLoop``: the reference in windows,
    the status, the failsafe), sampling on odometry.
    """

    def __init__(self, name: str, settings):
        self.name, self.gains = name, settings

    def settings_for(self, dt: float, vehicle: Quadrotor) -> ControllerSettings:
        """Return the ``ControllerSettings`` flown at Δt = ``dt`` on ``vehicle``."""
        settings = (self.gains.settings(dt) if isinstance(self.gains, PerSecondGains)
                    else self.gains)
        settings = settings.changed({'dt': dt, 'mass': vehicle.mass, 'gravity': list(GRAVITY),
                                     'sampling': 'odometry'}, running=False)
        most = min(max_thrust_of(settings) or vehicle.max_thrust, vehicle.max_thrust)
        return settings.changed({'max_thrust': settings.max_thrust or most}, running=False)

    def loop(self, dt, trajectory, plant):
        settings = self.settings_for(dt, plant.quad)
        return ControllerLoop(settings, law_from(settings))


class SE3Controller(Controller):
    """
    rotorpy's ``SE3Control`` (Lee et al.), its default gains, on the full flat outputs.

    Its ``cmd_acc`` output (F_des/m) is turned back into a = cmd_acc + g, so rotorpy's
    ``cmd_acc`` path (the same attitude loop as SE3Control's own) flies it like the others.
    """

    name = 'SE3Control (rotorpy)'

    def __init__(self, lead: int = 0):
        self.lead = lead           # ticks: the reference read at t_k + lead·Δt (a preview)

    def start(self, dt, trajectory, vehicle):
        super().start(dt, trajectory, vehicle)
        self.se3 = SE3Control(vehicle.params)

    def command(self, k, state):
        t = k * self.dt
        out = self.se3.update(t, state.as_rotorpy(),
                              flat_output(self.trajectory, t + self.lead * self.dt))
        return np.asarray(out['cmd_acc'], dtype=float) + GRAVITY, False


@dataclass(frozen=True)
class CascadeGains:
    """
    Gains of :class:`CascadeController`: PX4 v1.14's multicopter defaults (1/s, 1/s², …).

    ``position`` MPC_XY_P / MPC_Z_P (1/s); ``velocity_p``, ``velocity_i``, ``velocity_d``
    MPC_{XY,Z}_VEL_{P,I,D}_ACC (1/s, 1/s², 1); ``integral_limit`` (m/s²) bounds the integral
    term; ``max_tilt`` (deg) MPC_TILTMAX_AIR.
    """

    position: tuple = (0.95, 0.95, 1.0)
    velocity_p: tuple = (1.8, 1.8, 4.0)
    velocity_i: tuple = (0.4, 0.4, 2.0)
    velocity_d: tuple = (0.2, 0.2, 0.0)
    integral_limit: float = 3.0
    max_tilt: float = 45.0


class CascadeController(Controller):
    """
    A PX4-style cascade: P on position, PID on velocity, acceleration out.

        v_sp = K_p (b_d - b) + v_d
        a    = K_vp (v_sp - v) + K_vi ∫(v_sp - v) dt - K_vd (v_k - v_{k-1})/Δt + a_d

    (PX4's ``PositionControl``: D on the measured velocity's derivative, the integral
    clamped), then the tilt limit of ``core.laws.Limits`` on F = m (a - g), as PX4 limits
    the tilt of its thrust setpoint.
    """

    name = 'PX4-style P/PID cascade'

    def __init__(self, gains: CascadeGains | None = None, lead: int = 0):
        self.gains = gains or CascadeGains()
        self.lead = lead           # ticks: the reference read at t_k + lead·Δt (a preview)

    def start(self, dt, trajectory, vehicle):
        super().start(dt, trajectory, vehicle)
        self.integral, self.previous = np.zeros(3), None
        self.limits = Limits(0.0, self.gains.max_tilt)

    def command(self, k, state):
        g = self.gains
        point = self.trajectory.sample((k + self.lead) * self.dt)
        velocity_setpoint = np.multiply(g.position, point.position - state.position) \
            + point.velocity
        velocity_error = velocity_setpoint - state.velocity
        self.integral = np.clip(self.integral + np.multiply(g.velocity_i, velocity_error)
                                * self.dt, -g.integral_limit, g.integral_limit)
        rate = (np.zeros(3) if self.previous is None
                else (state.velocity - self.previous) / self.dt)
        self.previous = state.velocity
        a = (np.multiply(g.velocity_p, velocity_error) + self.integral
             - np.multiply(g.velocity_d, rate) + point.acceleration)
        force, saturated = self.limits.apply(self.mass * (a - GRAVITY), GRAVITY)
        return force / self.mass + GRAVITY, bool(saturated)


# --- cases and flights ---------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """
    A scenario on the quadrotor.

    Attributes
    ----------
    name : str
    trajectory : Trajectory
    t_final : float
        s.
    initial_position : tuple
        b_0, m (level, at rest, rotors at hover speed).
    wind : Wind
    transient : float
        s; the errors are taken over t ≥ transient (default: the second half).

    """

    name: str
    trajectory: Trajectory
    t_final: float = 10.0
    initial_position: tuple = (1.0, 0.0, 0.0)
    wind: Wind = field(default_factory=Wind)
    transient: float | None = None
    initial_velocity: tuple = (0.0, 0.0, 0.0)
    aero: bool = True

    @property
    def settled_from(self) -> float:
        return self.t_final / 2.0 if self.transient is None else self.transient


#: rotorpy's Dryden σ parameter of the gust case. It is not the gusts' standard deviation:
#: rotorpy drives its Tustin filter with unit uniform noise at every step, unscaled by the step,
#: so at its default 2 ms σ = 1 gives gusts of about 5 mm/s; these σ give 0.5-1.2 m/s
#: horizontally (docs/comparison.md states what a run measured).
DRYDEN_SIGMA = (200.0, 200.0, 50.0)
#: The paper's helix (Sec. V) unscaled: on the hummingbird it asks for 5.9 m/s² sideways
#: (31° of tilt) and 5.7 N of its 50 N, so it needs no scaling.
PAPER_HELIX = Helix()
CASES = {
    'helix': Case('helix', PAPER_HELIX),
    'hover_step': Case('hover_step', StepHover((0.0, 0.0, 0.0), (1.0, 0.0, 0.5), 1.0),
                       initial_position=(0.0, 0.0, 0.0)),
    'hover_step_shaped': Case('hover_step_shaped',
                              ShapedStep((0.0, 0.0, 0.0), (1.0, 0.0, 0.5), 1.0),
                              initial_position=(0.0, 0.0, 0.0)),
    'helix_wind': Case('helix_wind', PAPER_HELIX, wind=Wind('constant', (2.0, 0.0, 0.0))),
    'helix_dryden': Case('helix_dryden', PAPER_HELIX,
                         wind=Wind('dryden', (0.0, 0.0, 0.0), DRYDEN_SIGMA, 2.0, seed=1)),
}


@dataclass
class Flight:
    """
    One closed-loop flight: figures of merit and the signals at the controller's ticks.

    Attributes
    ----------
    controller, case : str
    dt : float
        Δt, s.
    rms_error, max_error : float or None
        RMS and max ‖b̃_k‖ over t_k ≥ the case's transient, m; None if it diverged first.
    max_thrust : float
        Largest commanded thrust ‖F_k‖, N (``metrics.max_thrust``).
    max_rotor_thrust : float
        Largest collective thrust of the rotors, N.
    time_saturated : float
        Time during which rotorpy clipped a rotor speed command, s.
    diverged : bool
        Stopped early: ‖b̃‖ > ``LOST_ERROR``, speed > ``LOST_SPEED``, rotorpy refused the
        command, or the controller gave up (an ERROR status or its failsafe: ``fly``).
    reason : str
    dv_max : float or None
        ΔV_max of eq. (35) from the FTS law's 𝒱_k (0 if it never rose); None for the others.
    metrics : Metrics
        ``core.simulate.metrics_of`` of the ticks flown (𝒱_k, b̃_k, F_k), as an offline or a
        ROS run accumulates them.
    series : dict
        At the ticks answered: those of ``core.simulate.SERIES`` (``t``, ``position``,
        ``velocity``, ``desired``, ``force``, ``position_error``, ``velocity_error``,
        ``lyapunov``, ``position_lyapunov``, ``saturated``; NaN certificates for the
        controllers that have none) and ``thrust``, ``error`` (‖b̃_k‖), ``tilt`` (the
        vehicle's, deg).

    """

    controller: str
    case: str
    dt: float
    rms_error: float | None
    max_error: float | None
    max_thrust: float
    max_rotor_thrust: float
    time_saturated: float
    diverged: bool
    reason: str
    dv_max: float | None
    metrics: Metrics = field(repr=False, default=None)
    series: dict = field(default_factory=dict, repr=False)
    max_vehicle_tilt: float | None = None   # deg: the vehicle's own, its largest
    #: (t, level, code) of the controller's status at each change, as /diagnostics shows it
    statuses: list = field(default_factory=list, repr=False)

    def summary(self) -> dict:
        """JSON-ready, without the series, the metrics and the statuses."""
        return {k: v for k, v in self.__dict__.items()
                if k not in ('series', 'metrics', 'statuses')}


def fly(controller: Controller, case: Case, dt: float, vehicle: str = 'hummingbird',
        step: float = 0.002) -> Flight:
    """
    Fly ``controller`` on rotorpy's ``vehicle`` through ``case`` at the period Δt = ``dt``.

    The one flight loop, ``core.flight.fly_stream``, on an ideal stream: at every tick
    t_k = kΔt, k = 0 … round(t_final/Δt), the controller reads the true state and answers,
    its force held until t_{k+1}. The flight stops, diverged, when ‖b̃‖ passes
    ``LOST_ERROR`` or the speed ``LOST_SPEED``, when rotorpy refuses the command, or when
    the controller gives up (an ERROR status, such as a sample its law refused, or its
    failsafe).
    """
    quad = Quadrotor(vehicle, step, case.wind, case.t_final, case.initial_position,
                     case.initial_velocity, case.aero)
    plant = QuadrotorPlant(quad, saturation=True, reference=case.trajectory)
    flown = fly_stream(controller.loop(dt, case.trajectory, plant), plant, case.trajectory,
                       Stream(), case.t_final, stop_at_error=True)
    return flight_of(controller.name, case, flown, flown.run('', dt, case.t_final), plant,
                     fts=isinstance(controller, FTSController))


def flight_of(name: str, case: Case, flown, run, plant: QuadrotorPlant,
              fts: bool = True) -> Flight:
    """Return the :class:`Flight` of ``flown`` (a ``StreamFlight``, its ``run()``) in ``case``."""
    series, metrics = run.series, run.metrics
    # a timer's late tick may answer t_{N+1}: its state is the last step's, as in run()
    rows = np.minimum(np.rint(series['t'] / run.dt).astype(int), len(flown.t) - 1)
    error = norm(series['position_error'])
    rms, max_e = settled_errors(series['t'], error, case, flown.diverged)
    series.update(error=error, thrust=norm(series['force']),
                  tilt=np.degrees(np.asarray(plant.tilts)[rows]))
    return Flight(name, case.name, run.dt, rms, max_e, float(metrics.max_thrust),
                  plant.rotor_peak, plant.time_saturated, flown.diverged, flown.reason,
                  float(metrics.dv_max) if fts and rows.size else None, metrics, series,
                  math.degrees(max(plant.tilts)), flown.statuses)


def settled_errors(t, error, case: Case, diverged: bool) -> tuple:
    """RMS and max of ‖b̃_k‖ (``error``, m) over t_k ≥ the case's transient; None if diverged."""
    after = t >= case.settled_from - 1e-9
    if diverged or not after.any():
        return None, None
    return float(np.sqrt(np.mean(error[after] ** 2))), float(error[after].max())


#: The FTS gains chosen for rotorpy's hummingbird (docs/comparison.md): the paper's β, κ at
#: its Δt = 0.01 s, carried to every Δt by :class:`PerSecondGains`.
FTS_GAINS = PerSecondGains()


def controllers(names=None) -> list[Controller]:
    """
    Fresh controllers of the comparison (each keeps state over a flight), by ``CONTROLLERS``.

    ``names`` picks some of them (all by default).
    """
    made = {name: make() for name, make in CONTROLLERS.items() if names is None or
            name in names}
    for name, controller in made.items():
        controller.name = name
    return list(made.values())


#: The controllers compared, by name: how to make a fresh one.
CONTROLLERS = {
    'discrete FTS, per-second gains': lambda: FTSController('', FTS_GAINS),
    'discrete FTS, kappa_rate 0.9': lambda: FTSController(
        '', PerSecondGains(1.0, 0.9, linear_kappa=True)),
    'discrete FTS, kappa_rate 0.45': lambda: FTSController(
        '', PerSecondGains(0.5, 0.45, linear_kappa=True)),
    'discrete FTS, paper β κ': lambda: FTSController(
        '', ControllerSettings(beta_rate=0.0, kappa_rate=0.0)),     # raw, per step
    'sampled continuous FTS': lambda: FTSController(
        '', ControllerSettings(scheme='continuous')),
    'SE3Control (rotorpy)': SE3Controller,
    'PX4-style P/PID cascade': CascadeController,
    # the fair rows (issue 18, part 6): the law under the cascade's limits (45°, no thrust
    # limit but the rotors'), the others given a preview of the reference (one Δt ahead: the
    # law aims b_{k+1} at b^d_{k+1}, eq. 4, and reads b^d_{k+2} for v^d_{k+1})
    "discrete FTS, the cascade's limits": lambda: FTSController(
        '', replace(FTS_GAINS, base=ControllerSettings(thrust_to_weight=100.0))),
    'SE3Control, reference Δt ahead': lambda: SE3Controller(lead=1),
    'PX4-style cascade, reference Δt ahead': lambda: CascadeController(lead=1),
}


# --- dftc_sim --plant rotorpy: one scenario of the three nodes' settings ----------------

def rotorpy_scenario(params: dict) -> tuple:
    """
    Check that {node: settings} make a ``rotorpy_plant`` run; return (plant, controller, case).

    The controller must sample on its timer (``sampling: timer``, the plant publishes at its
    own rate), with the vehicle's mass and rotorpy's gravity, and the nodes must agree on dt.

    Raises
    ------
    InvalidParameterError
        Naming the setting that does not fit.

    """
    from dftc_ros.core.simulate import Scenario
    from dftc_ros.core.trajectory import trajectory_from
    plant, controller = params['rotorpy_plant'], params['fts_controller']
    trajectory = params['trajectory_publisher']
    Scenario(plant, controller, trajectory)          # one dt, at least one step
    if controller.sampling != 'timer':
        raise InvalidParameterError('fts_controller.sampling must be timer with rotorpy_plant: '
                                    'its odometry comes at its own rate, off the grid')
    check_vehicle(plant, controller)
    if not plant.dt < controller.odom_timeout:
        raise InvalidParameterError(
            f'dt = {plant.dt:g} s must be below fts_controller.odom_timeout = '
            f'{controller.odom_timeout:g} s: in lockstep the odometry of t_k is up to dt ahead '
            "of the controller's clock")
    wind = Wind(plant.wind, plant.wind_velocity, plant.wind_sigma, plant.wind_altitude,
                plant.wind_seed)
    case = Case('rotorpy', trajectory_from(trajectory), plant.t_final, plant.initial_position,
                wind, None, plant.initial_velocity, plant.aero)
    return plant, controller, case


def check_vehicle(plant, controller) -> None:
    """
    Refuse a controller whose model is not the vehicle of ``rotorpy_plant`` settings.

    Raises
    ------
    InvalidParameterError
        If ``fts_controller.mass`` is not the vehicle's or its gravity not rotorpy's.

    """
    mass = float(VEHICLES[plant.vehicle]['mass'])
    if controller.mass != mass:
        raise InvalidParameterError(f'fts_controller.mass = {controller.mass:g} kg is not the '
                                    f"{plant.vehicle}'s {mass:g} kg")
    if tuple(controller.gravity) != tuple(GRAVITY.tolist()):
        raise InvalidParameterError(f'fts_controller.gravity = {list(controller.gravity)} is '
                                    f"not rotorpy's {GRAVITY.tolist()}")


def rotorpy_run(params: dict, stream=None):
    """
    Fly a ``rotorpy_plant`` scenario offline (core + rotorpy); return (Run, Flight).

    The loop of the three nodes in lockstep (``core.flight.fly_stream``, the controller's
    own ``ControllerLoop``): a = 0 until the controller's first tick at t_1, then at every t_k
    the law on the odometry stamped t_k, its a_k held until t_{k+1}; through ``stream``
    (latency, jitter, ...; none by default). The :class:`dftc_ros.core.simulate.Run` holds
    k = 1 ... N, as ``dftc_sim --plant rotorpy`` reads them back from its bag: the vehicle's
    true state at t_k and the law's answer (with a stream, the law answered its prediction).
    """
    plant, controller, case = rotorpy_scenario(params)
    model = QuadrotorPlant(Quadrotor(plant.vehicle, plant.step, case.wind, case.t_final,
                                     case.initial_position, case.initial_velocity, case.aero),
                           saturation=True)
    flown = fly_stream(controller, model, params['trajectory_publisher'], stream or Stream(),
                       plant.t_final, first_tick=1)
    run = flown.run(controller.scheme, plant.dt, plant.t_final)
    return run, flight_of('fts_controller', case, flown, run, model)
