"""Closed-loop runs of a law on the LGVI plant, offline (no ROS), sample by sample."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dftc_ros.core.errors import DftcError
from dftc_ros.core.metrics import dv_max, settling_time
from dftc_ros.core.model import State
from dftc_ros.core.plant import LGVIPlant
from dftc_ros.core.trajectory import Trajectory

CSV_COLUMNS = ('t', 'x', 'y', 'z', 'vx', 'vy', 'vz', 'xd', 'yd', 'zd', 'fx', 'fy', 'fz', 'V',
               'ex', 'ey', 'ez', 'evx', 'evy', 'evz', 'thrust', 'V_position')


@dataclass
class Run:
    """One run, sample k = 0 ... N (arrays over k; vectors as (N+1, 3)).

    ``velocity_error`` is the law's own ṽ_k (the discrete one for the discrete law);
    ``lyapunov`` is the law's 𝒱_k; ``diverged`` says the run stopped early on a
    non-finite or out-of-envelope state.
    """

    scheme: str
    dt: float
    t_final: float
    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    desired: np.ndarray
    force: np.ndarray
    position_error: np.ndarray
    velocity_error: np.ndarray
    lyapunov: np.ndarray
    position_lyapunov: np.ndarray
    saturated: np.ndarray
    diverged: bool = False
    reason: str = ''

    def summary(self, settling_tolerance: float = 1e-6) -> dict:
        """The Table I keys plus settling time, as plain JSON-ready values."""
        errors = np.linalg.norm(self.position_error, axis=1)
        thrust = np.linalg.norm(self.force, axis=1)
        return {
            'scheme': self.scheme,
            'dt': self.dt,
            't_final': self.t_final,
            'dV_max': dv_max(self.lyapunov),
            'final_position_error': float(errors[-1]) if errors.size else None,
            'max_thrust': float(thrust.max()) if thrust.size else None,
            'settling_time': settling_time(self.t, self.position_error, settling_tolerance),
            'settling_tolerance': settling_tolerance,
            'samples': int(self.t.size),
            'diverged': self.diverged,
            'reason': self.reason,
        }

    def rows(self):
        """Rows of run.csv in the order of ``CSV_COLUMNS``."""
        thrust = np.linalg.norm(self.force, axis=1)
        table = np.column_stack([
            self.t, self.position, self.velocity, self.desired, self.force, self.lyapunov,
            self.position_error, self.velocity_error, thrust, self.position_lyapunov])
        return table


def steps_for(t_final: float, dt: float) -> int:
    """N = round(t_final/Δt): the number of steps of a run."""
    return int(round(t_final / dt))


def simulate(law, plant: LGVIPlant, trajectory: Trajectory, initial: State,
             t_final: float, scheme: str = '') -> Run:
    """Run ``law`` in closed loop on ``plant`` from ``initial`` for N = round(t_final/Δt) steps.

    The force is computed at every sample k = 0 ... N (the last one for the certificate)
    and applied for k < N. A state that leaves the core's envelope ends the run and marks it
    diverged instead of raising.
    """
    dt = plant.model.dt
    n = steps_for(t_final, dt)
    need = law.preview_points
    samples = {name: [] for name in ('t', 'b', 'v', 'bd', 'f', 'e', 'ev', 'lyap', 'vpos',
                                     'sat')}
    state, diverged, reason = initial, False, ''
    for k in range(n + 1):
        t = k * dt
        preview = trajectory.preview(k, dt, need)
        try:
            command = law.force(state, preview)
        except DftcError as error:
            diverged, reason = True, f'k = {k}: {error}'
            break
        cert = command.certificate
        for name, value in (('t', t), ('b', state.position), ('v', state.velocity),
                            ('bd', preview.points[0].position), ('f', command.force),
                            ('e', cert.position_error), ('ev', cert.velocity_error),
                            ('lyap', cert.lyapunov), ('vpos', cert.position_lyapunov),
                            ('sat', cert.saturated)):
            samples[name].append(value)
        if k == n:
            break
        try:
            state = plant.step(state, command.force, t)
        except DftcError as error:
            diverged, reason = True, f'k = {k + 1}: {error}'
            break

    def arr(name, width=None):
        data = np.array(samples[name], dtype=float)
        return data.reshape(-1, width) if width else data

    return Run(scheme, dt, t_final, arr('t'), arr('b', 3), arr('v', 3), arr('bd', 3),
               arr('f', 3), arr('e', 3), arr('ev', 3), arr('lyap'), arr('vpos'),
               np.array(samples['sat'], dtype=bool), diverged, reason)
