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
The one parameter table of dftc_ros: names, defaults, ranges and units.

Both the ROS nodes (their ``ParameterDescriptor``s and set-parameter checks) and the core
(the constructors of gains, models and trajectories) read this table, so the two cannot
disagree. Every entry names its unit; ranges are closed unless ``open_min``/``open_max``.
"""

from __future__ import annotations

from dataclasses import dataclass
import difflib
import math

from dftc_ros.core.errors import InvalidParameterError
import numpy as np

DOUBLE = 'double'
DOUBLE_ARRAY = 'double_array'
STRING = 'string'
BOOL = 'bool'
INTEGER = 'integer'


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its ROS name, type, default, allowed values and unit."""

    name: str
    kind: str
    default: object
    unit: str
    description: str
    minimum: float | None = None
    maximum: float | None = None
    open_min: bool = False
    open_max: bool = False
    lengths: tuple[int, ...] = ()
    choices: tuple[str, ...] = ()
    read_only: bool = False
    element_min: float | None = None
    element_max: float | None = None

    def range_text(self) -> str:
        """Say the allowed values in words, as used in error messages and the README."""
        if self.choices:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        parts = []
        if self.minimum is not None or self.maximum is not None:
            lo = '(' if self.open_min else '['
            hi = ')' if self.open_max else ']'
            lo_v = '-inf' if self.minimum is None else f'{self.minimum:g}'
            hi_v = 'inf' if self.maximum is None else f'{self.maximum:g}'
            parts.append(f'{lo}{lo_v}, {hi_v}{hi}')
        if self.lengths:
            parts.append('length ' + ' or '.join(str(n) for n in self.lengths))
        if self.element_min is not None or self.element_max is not None:
            lo_v = '-inf' if self.element_min is None else f'{self.element_min:g}'
            hi_v = 'inf' if self.element_max is None else f'{self.element_max:g}'
            parts.append(f'elements in [{lo_v}, {hi_v}]')
        return ', '.join(parts) if parts else 'any'

    def check(self, value: object) -> object:
        """
        Return ``value`` normalised (floats, tuples) or raise naming the rule it breaks.

        Raises
        ------
        InvalidParameterError
            If the type, length, range or choice is wrong, or a number is not finite.

        """
        where = f"parameter '{self.name}'"
        if self.kind == STRING:
            if not isinstance(value, str):
                raise InvalidParameterError(f'{where} must be a string, got {value!r}')
            if self.choices and value not in self.choices:
                raise InvalidParameterError(
                    f'{where} = {value!r} is not {self.range_text()}')
            return value
        if self.kind == BOOL:
            if not isinstance(value, bool):
                raise InvalidParameterError(f'{where} must be true or false, got {value!r}')
            return value
        if self.kind == INTEGER:
            if isinstance(value, bool) or not isinstance(value, int):
                raise InvalidParameterError(f'{where} must be an integer, got {value!r}')
            self._check_range(value, where, self.minimum, self.maximum)
            return int(value)
        if self.kind == DOUBLE:
            number = _as_float(value, where)
            self._check_range(number, where, self.minimum, self.maximum)
            return number
        if self.kind == DOUBLE_ARRAY:
            if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
                raise InvalidParameterError(
                    f'{where} must be a list of numbers ({self.range_text()}), got {value!r}')
            numbers = tuple(_as_float(v, f'{where}[{i}]') for i, v in enumerate(value))
            if self.lengths and len(numbers) not in self.lengths:
                raise InvalidParameterError(
                    f'{where} has {len(numbers)} elements; it needs '
                    + ' or '.join(str(n) for n in self.lengths))
            for i, number in enumerate(numbers):
                self._check_range(number, f'{where}[{i}]', self.element_min, self.element_max)
            return numbers
        raise AssertionError(f'unknown parameter kind {self.kind!r}')  # pragma: no cover

    def check_each(self, values) -> object:
        """
        ``values`` (a number or an array of one per vehicle) checked element by element.

        Returns a float, or a float array of the same shape; the error names the first
        vehicle that breaks the rule.
        """
        if np.ndim(values) == 0:
            return self.check(values.item() if isinstance(values, np.generic) else values)
        array = np.asarray(values, dtype=float)
        for i, value in enumerate(array.reshape(-1)):
            try:
                self.check(float(value))
            except InvalidParameterError as error:
                raise InvalidParameterError(f'vehicle {i}: {error}') from None
        return array

    def _check_range(self, number, where, lo, hi):
        low_bad = lo is not None and (number <= lo if self.open_min else number < lo)
        high_bad = hi is not None and (number >= hi if self.open_max else number > hi)
        if low_bad or high_bad:
            raise InvalidParameterError(f'{where} = {number:g} is outside {self.range_text()}')


def _as_float(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InvalidParameterError(f'{where} must be a number, got {value!r}')
    number = float(value)
    if not math.isfinite(number):
        raise InvalidParameterError(f'{where} must be finite, got {number!r}')
    return number


def _table(*specs: ParamSpec) -> dict[str, ParamSpec]:
    return {spec.name: spec for spec in specs}


_BIG = 1e6  # m, m/s, N: beyond this a value is a mistake, not a vehicle

MASS = ParamSpec('mass', DOUBLE, 4.0, 'kg', 'vehicle mass m', 0.0, 1e4, open_min=True,
                 read_only=True)
DT = ParamSpec('dt', DOUBLE, 0.01, 's', 'sampling period Δt of the discrete-time loop',
               0.0, 10.0, open_min=True, read_only=True)
GRAVITY = ParamSpec('gravity', DOUBLE_ARRAY, (0.0, 0.0, -9.81), 'm/s^2',
                    'gravity vector in the world frame (ENU: (0, 0, -9.81); paper: (0, 0, +9.81))',
                    lengths=(3,), element_min=-100.0, element_max=100.0, read_only=True)
P_VALUE = ParamSpec('p', DOUBLE, 1.2, '1', 'FTS exponent p of eqs. (16), (17), (27)',
                    1.0, 2.0, open_min=True, open_max=True)

INITIAL_POSITION = ParamSpec('initial_position', DOUBLE_ARRAY, (1.0, 0.0, 0.0), 'm',
                             'position b_0 at t = 0 in the world frame', lengths=(3,),
                             element_min=-_BIG, element_max=_BIG, read_only=True)
INITIAL_VELOCITY = ParamSpec('initial_velocity', DOUBLE_ARRAY, (0.0, 0.0, 0.0), 'm/s',
                             'velocity v_0 at t = 0 in the world frame', lengths=(3,),
                             element_min=-_BIG, element_max=_BIG, read_only=True)
WORLD_FRAME = ParamSpec('world_frame', STRING, 'odom', '', 'header.frame_id of odom (REP-105)')
BODY_FRAME = ParamSpec('body_frame', STRING, 'base_link', '',
                       'child_frame_id of odom (REP-105)')
AUTOSTART = ParamSpec('autostart', BOOL, True, '', 'start the run at once; if false, publish '
                      'sample 0 (no force applied) until a call of the ~/start service '
                      '(std_srvs/Trigger)', read_only=True)

PLANT = _table(
    MASS, DT, GRAVITY, INITIAL_POSITION, INITIAL_VELOCITY,
    ParamSpec('t_final', DOUBLE, 5.0, 's', 'end of the run; 0 runs until stopped',
              0.0, 1e7),
    ParamSpec('mode', STRING, 'lockstep', '', 'lockstep: step when the force for the last '
              'odometry arrives; realtime: step on a wall timer at 1/dt with a zero-order hold',
              choices=('lockstep', 'realtime'), read_only=True),
    ParamSpec('disturbance_force', DOUBLE_ARRAY, (0.0, 0.0, 0.0), 'N',
              'constant disturbance force added to the control force (world frame)',
              lengths=(3,), element_min=-_BIG, element_max=_BIG),
    ParamSpec('disturbance_amplitude', DOUBLE_ARRAY, (0.0, 0.0, 0.0), 'N',
              'amplitude of a sinusoidal disturbance force (world frame)',
              lengths=(3,), element_min=-_BIG, element_max=_BIG),
    ParamSpec('disturbance_frequency', DOUBLE, 0.0, 'Hz',
              'frequency of the sinusoidal disturbance', 0.0, 1e3),
    ParamSpec('force_timeout', DOUBLE, 5.0, 's',
              'wall time without a force setpoint: lockstep gives up and stops; realtime '
              'applies stale_force', 0.0, 3600.0, open_min=True),
    ParamSpec('stale_force', STRING, 'zero', '', 'realtime: force applied once the last '
              'setpoint is older than force_timeout (hold = keep it, zero = none)',
              choices=('hold', 'zero')),
    WORLD_FRAME, BODY_FRAME,
    ParamSpec('clock_decimation', INTEGER, 1, '1', 'publish /clock on every n-th step only '
              '(and on every re-sent sample), as gazebo_ros publishes /clock at a rate below '
              'its step rate; each /clock costs every use_sim_time node a wake-up',
              1, 1000),
    AUTOSTART,
    ParamSpec('wait_for_controller', BOOL, True, '', 'realtime: publish the initial state at '
              't = 0 every 0.05 s without stepping until a force_setpoint stamped t = 0 answers '
              'it, at start-up and after ~/start too (autostart false); false: step from the '
              'start, with zero force until a setpoint comes. Lockstep always waits for its '
              'answer', read_only=True),
    ParamSpec('odom_dropout_start', DOUBLE, 0.0, 's', 'fault injection: the plant publishes '
              'no odometry for the samples t_k in [odom_dropout_start, odom_dropout_start + '
              'odom_dropout_duration) while running (a lost link; /clock goes on; WARN '
              '"dropping odometry"). Lockstep steps those samples at once, holding the last '
              'force: for a controller sampling on odometry, which has nothing to answer',
              0.0, 1e7),
    ParamSpec('odom_dropout_duration', DOUBLE, 0.0, 's', 'fault injection: how long the '
              'odometry dropout lasts; 0: none', 0.0, 1e7),
)

#: rotorpy_plant: rotorpy's quadrotor (dftc_ros.sim.quadrotor); its mass and gravity are the
#: vehicle's own (hummingbird 0.5 kg, crazyflie 0.03 kg; gravity (0, 0, -9.81) m/s², ENU).
ROTORPY_PLANT = _table(
    ParamSpec('vehicle', STRING, 'hummingbird', '', "rotorpy's vehicle parameters, as shipped: "
              'hummingbird (AscTec Hummingbird, 0.5 kg) or crazyflie (0.03 kg)',
              choices=('hummingbird', 'crazyflie'), read_only=True),
    ParamSpec('dt', DOUBLE, 0.01, 's', "the controller's period Δt: lockstep waits at every "
              't_k = k·Δt (k ≥ 1) for the command stamped t_k; realtime ignores it',
              0.0, 10.0, open_min=True, read_only=True),
    ParamSpec('step', DOUBLE, 0.002, 's', 'longest integration step of rotorpy (RK45); a '
              'hold of Δt is split into ceil(Δt/step) equal steps', 0.0, 0.1, open_min=True,
              read_only=True),
    ParamSpec('odom_rate', DOUBLE, 500.0, 'Hz', 'odometry is published at the first '
              'integration step at or after each multiple of 1/odom_rate, stamped with its '
              "own time (not the controller's grid)", 0.0, 1e4, open_min=True,
              read_only=True),
    INITIAL_POSITION, INITIAL_VELOCITY,
    ParamSpec('t_final', DOUBLE, 0.0, 's', 'end of the run; 0 runs until stopped', 0.0, 1e7,
              read_only=True),
    ParamSpec('mode', STRING, 'realtime', '', 'realtime: integrate to the wall clock, '
              'odometry stamped with it, the latest command held; lockstep: deterministic, '
              'simulated time on /clock, advancing only when the command for each tick has '
              'come', choices=('realtime', 'lockstep'), read_only=True),
    ParamSpec('command', STRING, 'accel', '', 'accel: fly accel_setpoint '
              '(geometry_msgs/Vector3Stamped, a = F/m + g); force: fly force_setpoint '
              "(geometry_msgs/WrenchStamped, F); both world frame, into rotorpy's cmd_acc = "
              'a - g', choices=('accel', 'force'), read_only=True),
    ParamSpec('aero', BOOL, True, '', "rotorpy's aerodynamic forces: parasitic and rotor drag, "
              'translational lift', read_only=True),
    ParamSpec('wind', STRING, 'none', '', "rotorpy's wind: none, constant (wind_velocity) or "
              'dryden (wind_velocity plus Dryden gusts)', choices=('none', 'constant', 'dryden'),
              read_only=True),
    ParamSpec('wind_velocity', DOUBLE_ARRAY, (0.0, 0.0, 0.0), 'm/s', 'mean wind, world frame',
              lengths=(3,), element_min=-100.0, element_max=100.0, read_only=True),
    ParamSpec('wind_sigma', DOUBLE_ARRAY, (200.0, 200.0, 50.0), '1', "rotorpy's Dryden "
              "intensity parameter per axis (not the gusts' standard deviation: 200 gives "
              'about 1 m/s at a 2 ms step, docs/comparison.md)', lengths=(3,),
              element_min=0.0, element_max=1e4, read_only=True),
    ParamSpec('wind_altitude', DOUBLE, 2.0, 'm', 'Dryden operating altitude (its length '
              'scales)', 0.0, 1e4, open_min=True, read_only=True),
    ParamSpec('wind_seed', INTEGER, 0, '1', 'seed of the Dryden gusts: one seed, one gust',
              0, 2**31 - 1, read_only=True),
    ParamSpec('force_timeout', DOUBLE, 5.0, 's', 'wall time without a command: lockstep gives '
              'up and stops; realtime applies stale_command', 0.0, 3600.0, open_min=True),
    ParamSpec('stale_command', STRING, 'hover', '', 'realtime: command once the last one is '
              'older than force_timeout (hover: a = 0, the hover thrust; hold: keep it)',
              choices=('hover', 'hold')),
    WORLD_FRAME, BODY_FRAME, AUTOSTART,
    ParamSpec('wait_for_controller', BOOL, True, '', 'realtime: publish the initial state '
              'every 0.05 s without integrating until the first command comes, at start-up and '
              'after ~/start too (autostart false); false: integrate from the start at hover '
              'thrust. Lockstep always waits for its answer', read_only=True),
)

CONTROLLER = _table(
    ParamSpec('scheme', STRING, 'discrete', '', "discrete: the paper's eq. (26); continuous: "
              'the sampled continuous FTS law (docs/model.md)',
              choices=('discrete', 'continuous')),
    ParamSpec('sampling', STRING, 'odometry', '', 'odometry: one force per odometry sample, '
              'stamped on the Δt grid (exact; lockstep runs); timer: the controller samples '
              'on its own clock every Δt from the latest odometry predicted to t_k (any '
              'odometry rate and stamps)', choices=('odometry', 'timer'), read_only=True),
    MASS, DT, GRAVITY,
    ParamSpec('P', DOUBLE_ARRAY, (4.0,), '1/m^2 (scaled)',
              'gain P of eq. (5): 1 value (P·I), 3 (diagonal) or 9 (row-major SPD matrix)',
              lengths=(1, 3, 9), element_min=-_BIG, element_max=_BIG),
    ParamSpec('beta', DOUBLE, 0.01, '1', 'gain β of eqs. (16)-(17), per step: used only '
              'with beta_rate 0 (the paper cases)', 0.0, _BIG, open_min=True),
    ParamSpec('kappa', DOUBLE, 0.009, '1', 'gain κ of eqs. (27), (30), per step: used only '
              'with kappa_rate 0 (the paper cases)', 0.0, _BIG, open_min=True),
    ParamSpec('beta_rate', DOUBLE, 1.0, '1/s', 'β per second: β = beta_rate·Δt, so the '
              'position error converges at the same rate in seconds whatever Δt is (1.0: the '
              "paper's β = 0.01 at Δt = 0.01 s); 0 uses beta", 0.0, _BIG),
    ParamSpec('kappa_rate', DOUBLE, 4.18, '(m/s)^(2-2/p)/s', 'κ per second: '
              'κ = kappa_rate·Δt^(3-2/p), so the l-loop of eq. (30) keeps its rate in seconds '
              "whatever Δt is (4.18: the paper's κ = 0.009 at Δt = 0.01 s, p = 1.2); 0 uses "
              'kappa', 0.0, _BIG),
    P_VALUE,
    ParamSpec('P_r', DOUBLE_ARRAY, (5.0,), '1', 'gain P_r of the sampled continuous law: 1, 3 '
              'or 9 values as for P', lengths=(1, 3, 9), element_min=-_BIG, element_max=_BIG),
    ParamSpec('kappa_t', DOUBLE, 0.8, '1', 'gain κ_t of the sampled continuous law', 0.0, _BIG,
              open_min=True),
    ParamSpec('max_thrust', DOUBLE, 0.0, 'N', 'largest ‖F‖, the part against gravity kept '
              'first; 0: thrust_to_weight sets the limit', 0.0, _BIG),
    ParamSpec('thrust_to_weight', DOUBLE, 2.0, '1', 'with max_thrust 0, the largest ‖F‖ as a '
              'multiple of the hover thrust m‖g‖ (2: 78.5 N for the 4 kg of the paper, above '
              'the 46-55 N its runs need); 0 with max_thrust 0 means no limit', 0.0, 100.0),
    ParamSpec('min_thrust', DOUBLE, 0.1, '1', 'least part of F against gravity, as a '
              'fraction of the weight m‖g‖: F never 0, never below the horizon; 0: no minimum',
              0.0, 1.0, open_max=True),
    ParamSpec('max_tilt', DOUBLE, 45.0, 'deg', 'limit of the angle between F and the direction '
              'opposite to gravity; 0 means no limit. Beyond it the part of F against gravity '
              'is kept and the horizontal part shrunk (vertical first, as PX4)',
              0.0, 90.0, open_max=True),
    ParamSpec('world_frame', STRING, 'odom', '', 'frame the odometry pose must be given in'),
    ParamSpec('odom_reliability', STRING, 'reliable', '', 'QoS reliability of the odom '
              'subscription: reliable (the bundled plants; a lockstep loop needs every sample) '
              'or best_effort, which also matches a best-effort publisher (sensor-data QoS, '
              'as many motion-capture and autopilot bridges publish odometry)',
              choices=('reliable', 'best_effort'), read_only=True),
    ParamSpec('odom_timeout', DOUBLE, 0.5, 's', 'time without valid odometry, on the node clock '
              '(sim time with use_sim_time) or on the steady clock, after which the controller '
              'enters its failsafe',
              0.0, 60.0, open_min=True),
    ParamSpec('reference_timeout', DOUBLE, 0.5, 's', 'steady (wall) time that odometry may '
              'wait for its reference points before the controller enters its failsafe',
              0.0, 60.0, open_min=True),
    ParamSpec('failsafe', STRING, 'hold', '', 'output while odometry is stale or the '
              'reference is missing: hold = the hover force -m g, zero = no force, silent = no '
              "setpoint at all (an autopilot's own offboard-loss failsafe then acts: PX4 "
              "COM_OF_LOSS_T, ArduPilot's guided timeout)",
              choices=('hold', 'zero', 'silent')),
    ParamSpec('max_prediction', DOUBLE, 0.3, 's', 'timer sampling: odometry is rolled '
              'forward to the tick over the commands sent since its stamp, for at most this '
              'long; older odometry is a fault (the failsafe, with the reason)',
              0.0, 60.0, open_min=True),
    ParamSpec('prediction_tolerance', DOUBLE, 0.1, 'm', 'timer sampling: odometry farther '
              'than this from where the model predicted it is reported as WARN', 0.0, _BIG,
              open_min=True),
    ParamSpec('max_position_error', DOUBLE, 5.0, 'm', 'a tracking error ‖b̃‖ beyond this is '
              'reported as ERROR (the vehicle is being lost); the law keeps commanding',
              0.0, _BIG, open_min=True),
    ParamSpec('position_limit', DOUBLE, 1e4, 'm', 'odometry or reference positions beyond '
              'this magnitude are rejected as absurd', 0.0, _BIG, open_min=True),
    ParamSpec('speed_limit', DOUBLE, 1e3, 'm/s', 'odometry velocities beyond this magnitude '
              'are rejected as absurd', 0.0, _BIG, open_min=True),
    ParamSpec('certificate_fields', BOOL, True, '', 'also publish the certificate by name on '
              'certificate_fields (diagnostic_msgs/DiagnosticArray, one key per field and the '
              'thrust), which Foxglove and PlotJuggler plot by name (docs/views.md)'),
    ParamSpec('flown_path_period', DOUBLE, 0.2, 's', 'wall time between two flown_path '
              'messages (nav_msgs/Path of the positions answered, one pose per message, not per '
              'sample); 0: no flown_path', 0.0, 3600.0),
    ParamSpec('flown_path_length', INTEGER, 1000, '1', 'poses kept in flown_path, the newest '
              '(1000 at 0.2 s: the last 200 s)', 1, 100000),
)

TRAJECTORY = _table(
    ParamSpec('type', STRING, 'helix', '', 'helix, circle, hover or waypoints',
              choices=('helix', 'circle', 'hover', 'waypoints')),
    DT,
    ParamSpec('radius_x', DOUBLE, 0.4, 'm', 'helix: x = centre_x + radius_x·sin(omega·t)',
              -_BIG, _BIG),
    ParamSpec('radius_y', DOUBLE, 0.6, 'm', 'helix: y = centre_y + radius_y·cos(omega·t)',
              -_BIG, _BIG),
    ParamSpec('radius', DOUBLE, 1.0, 'm', 'circle radius', -_BIG, _BIG),
    ParamSpec('omega', DOUBLE, math.pi, 'rad/s', 'angular rate of helix and circle',
              -1e4, 1e4),
    ParamSpec('climb_rate', DOUBLE, 0.4, 'm/s', 'helix: z = centre_z + climb_rate·t',
              -_BIG, _BIG),
    ParamSpec('centre', DOUBLE_ARRAY, (0.0, 0.0, 0.0), 'm',
              'offset of helix and circle; the hover setpoint', lengths=(3,),
              element_min=-_BIG, element_max=_BIG),
    ParamSpec('waypoints', DOUBLE_ARRAY, (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0), 'm',
              'waypoints: x, y, z of 2 to 20 points, flown in straight lines at speed from the '
              'first, then held at the last; the corners blended as a setpoint moved is '
              '(max_acceleration, max_jerk; 0: sharp corners)',
              lengths=tuple(range(6, 61, 3)), element_min=-_BIG, element_max=_BIG),
    ParamSpec('speed', DOUBLE, 0.5, 'm/s', 'waypoints: the speed along each straight line',
              0.0, 1e3, open_min=True),
    ParamSpec('preview_points', INTEGER, 50, '1',
              'points per reference message (t_k ... t_{k+n-1}); a new one goes out when half '
              'is used; the discrete law needs 3 ahead', 6, 1000),
    ParamSpec('max_acceleration', DOUBLE, 3.0, 'm/s^2', 'a change of the trajectory while '
              'running (a setpoint moved) blends the old into the new along a minimum-jerk '
              'path whose extra acceleration stays below this; 0: switch at once (a jump)',
              0.0, _BIG),
    ParamSpec('max_jerk', DOUBLE, 10.0, 'm/s^3', "the blend's extra jerk stays below this",
              0.0, _BIG, open_min=True),
    ParamSpec('world_frame', STRING, 'odom', '', 'header.frame_id of the reference'),
    ParamSpec('path_duration', DOUBLE, 30.0, 's', 'desired_path (nav_msgs/Path, transient '
              'local: sent once, kept for late subscribers) shows the trajectory from its t = 0 '
              'to this t; sent again when t = 0 moves or the trajectory changes; 0: no '
              'desired_path', 0.0, 1e5),
    ParamSpec('path_points', INTEGER, 1000, '1', 'poses of desired_path, evenly spaced in time',
              2, 100000),
)

NODE_TABLES = {
    'lgvi_plant': PLANT,
    'fts_controller': CONTROLLER,
    'trajectory_publisher': TRAJECTORY,
    'rotorpy_plant': ROTORPY_PLANT,
}
#: The plants a run can fly (``dftc_sim --plant``), each an executable of the package.
PLANTS = ('lgvi_plant', 'rotorpy_plant')


#: Parameters every rclpy node has, which no table declares.
ROS_PARAMETERS = frozenset({'use_sim_time', 'start_type_description_service'})


def unknown_parameter(node: str, name: str) -> InvalidParameterError:
    """Return the error for a key unknown to ``node``'s table, with the closest known name."""
    table = NODE_TABLES[node]
    close = difflib.get_close_matches(name, table, n=1)
    hint = f'; did you mean {close[0]!r}?' if close else f'; known: {", ".join(sorted(table))}'
    return InvalidParameterError(f'{node}: unknown parameter {name!r}{hint}')


def markdown_table(node: str) -> str:
    """Tabulate the parameters of ``node`` in Markdown (name, default, unit, range, meaning)."""
    rows = ['| parameter | default | unit | allowed | read-only | meaning |',
            '|---|---|---|---|---|---|']
    for spec in NODE_TABLES[node].values():
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        rows.append(f'| `{spec.name}` | `{default}` | {spec.unit or "-"} | {spec.range_text()} '
                    f'| {"yes" if spec.read_only else "no"} | {spec.description} |')
    return '\n'.join(rows)


if __name__ == '__main__':  # python -m dftc_ros.core.params: the README's parameter tables
    for _node in NODE_TABLES:
        print(f'#### `{_node}`\n\n{markdown_table(_node)}\n')


def wildcard_typo(name: str) -> str | None:
    """
    Return the warning for a ``/**`` key that looks like a typo of one of our parameters, or None.

    ROS accepts unknown keys in a wildcard section (``robot_name`` or ``qos_overrides.*`` are
    meant for others), so they are never refused; a key close to one that some node of ours
    declares is most likely a typo, and worth a warning.
    """
    known = {key for table in NODE_TABLES.values() for key in table}
    if name in known or name in ROS_PARAMETERS:
        return None
    close = difflib.get_close_matches(name, known, n=1, cutoff=0.75)
    if not close:
        return None
    return (f'wildcard section: no node of dftc_ros has a parameter {name!r}; did you mean '
            f'{close[0]!r}? (ignored, as ROS ignores unknown keys there)')
