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
Tests that fail on the mistakes an implementation of the paper can make.

Each test builds the mistake on purpose (a "mutant": analytic v_d, gravity or force sign
flipped, the exponent 1 - 1/p written 1/p, a sign lost in eq. 16/30, β and κ swapped) and
shows that a check the real suite applies to the real law catches it, while the real law
passes the same check. If these tests fail, the targets and identities elsewhere could be
met by a wrong law.
"""

import copy
from pathlib import Path

from dftc_ros.config import load_params, scenario_of, with_overrides
from dftc_ros.core.laws import DiscreteFTSLaw, DiscreteGains, law_from
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.plant import LGVIPlant, plant_from
from dftc_ros.core.simulate import run_scenario, simulate
from dftc_ros.core.trajectory import Helix, ReferencePoint, Trajectory, trajectory_from
import numpy as np
import paper_form as ref
import pytest

CONFIG = Path(__file__).resolve().parents[1] / 'config'
CASES = {0.01: 'paper_dt0p01.yaml', 0.05: 'paper_dt0p05.yaml', 0.1: 'paper_dt0p1.yaml'}


def paper(dt: float, **overrides) -> dict:
    return with_overrides(load_params(CONFIG / CASES[dt]), overrides)


def run(params: dict, law=None, trajectory=None):
    """Run a paper case, optionally with another law or another preview source."""
    if law is None and trajectory is None:
        return run_scenario(scenario_of(params))
    law = law or law_from(params['fts_controller'])
    plant, initial = plant_from(params['lgvi_plant'])
    trajectory = trajectory or trajectory_from(params['trajectory_publisher'])
    return simulate(law, plant, trajectory, initial, params['lgvi_plant'].t_final)


def final_error(result) -> float:
    return float(np.linalg.norm(result.position_error[-1]))


class AnalyticVelocityPreview(Trajectory):
    """
    Mutant preview: b^d_{k+1}, b^d_{k+2} rebuilt from the analytic v_d, as if v^d = v_d(t).

    ``both``: the law then uses ṽ_k = v_k - v_d(t_k) and v^d_{k+1} = v_d(t_{k+1}) (the naive
    implementation); ``next``: only v^d_{k+1} = v_d(t_{k+1}). b^d_k stays exact, so the run's
    position errors are the true ones.
    """

    def __init__(self, trajectory: Trajectory, mode: str):
        self.trajectory, self.mode = trajectory, mode

    def preview(self, k, dt, n=3):
        exact = self.trajectory.preview(k, dt, n)
        d0 = exact[0].position
        d1 = d0 + dt * exact[0].velocity if self.mode == 'both' else exact[1].position
        d2 = d1 + dt * exact[1].velocity
        return tuple(ReferencePoint(d, p.velocity, p.acceleration)
                     for d, p in zip((d0, d1, d2), exact))


class NegatedForce:
    """Mutant law: returns φ_k where F_k = -φ_k is due (the paper's sign convention missed)."""

    def __init__(self, law):
        self.law, self.preview_points, self.scheme = law, law.preview_points, law.scheme

    def step(self, b, v, preview):
        out = self.law.step(b, v, preview)
        return out._replace(force=-out.force)

    force = step


def mutated_gains(gains: DiscreteGains, **fields) -> DiscreteGains:
    """Return a copy of ``gains`` with fields set past validation (only mutants need this)."""
    mutant = copy.copy(gains)
    for name, value in fields.items():
        object.__setattr__(mutant, name, value)
    return mutant


def wrong_exponent(gains: DiscreteGains) -> DiscreteGains:
    """Gains whose law computes (·)^{1/p} where (·)^{1-1/p} is due: p' = p/(p-1)."""
    return mutated_gains(gains, p=gains.p / (gains.p - 1.0))


# closed loop on the paper cases ------------------------------------------------------------

@pytest.mark.parametrize('mode', ['both', 'next'])
@pytest.mark.parametrize('dt', sorted(CASES))
def test_analytic_desired_velocity_stalls_at_millimetres(dt, mode):
    params = paper(dt)
    exact = run(params)
    assert final_error(exact) <= 1e-9
    mutant = run(params, trajectory=AnalyticVelocityPreview(
        trajectory_from(params['trajectory_publisher']), mode))
    assert not mutant.diverged
    errors = np.linalg.norm(mutant.position_error, axis=1)
    tail = errors[-len(errors) // 5:]
    assert tail.min() > 1e-3          # stalled: not converging, however slowly
    assert tail.max() < 1.0           # but still tracking: the mistake is a subtle one


@pytest.mark.parametrize('dt', sorted(CASES))
def test_gravity_sign_mismatch_breaks_convergence(dt):
    params = paper(dt)
    flipped = params['fts_controller'].changed({'gravity': (0.0, 0.0, -9.81)}, running=False)
    mutant = run(params, law=law_from(flipped))
    assert final_error(mutant) > 0.1
    # Flipping it in the plant as well is a consistent (ENU) set-up, and converges again.
    consistent = paper(dt, gravity=(0.0, 0.0, -9.81))
    assert final_error(run(consistent)) <= 1e-9


@pytest.mark.parametrize('dt', sorted(CASES))
def test_force_sign_flip_is_caught(dt):
    params = paper(dt)
    mutant = run(params, law=NegatedForce(law_from(params['fts_controller'])))
    assert mutant.diverged or final_error(mutant) > 1.0


def test_wrong_exponent_misses_the_targets():
    for dt in sorted(CASES):
        params = paper(dt)
        law = law_from(params['fts_controller'])
        mutant = run(params, law=DiscreteFTSLaw(law.model, wrong_exponent(law.gains)))
        assert final_error(mutant) > 1e-6
        if dt == 0.01:
            assert mutant.summary()['max_thrust'] > 46.0


@pytest.mark.parametrize('p, meets', [(1.1, False), (1.2, True), (1.5, False)])
def test_the_exponent_decides_the_binding_case(p, meets):
    # Δt = 0.05, t_f = 10 s is the case with the fewest steps (200): p near 1 is too slow
    # while the error is large, p near 2 too slow once it is small (docs/p_sweep.md).
    summary = run(paper(0.05, p=p)).summary()
    assert summary['dV_max'] <= 1e-20            # every p keeps the certificate
    assert (summary['final_position_error'] <= 1e-9) == meets


# one step: the identity check of test_core_identities.py rejects every mutant ----------------

MODEL = VehicleModel(4.0, 0.05, (0.0, 0.0, 9.81))
GAINS = DiscreteGains(4.0, 0.01, 0.009, 1.2)
HELIX = Helix()


def surface_defect(law, model=MODEL, gains=GAINS, k=7, offset=(0.05, -0.03, 0.02),
                   velocity_offset=(0.1, 0.0, -0.2), preview_source=HELIX) -> float:
    """
    ‖l_{k+1} - 𝓛 l_k‖ / ‖l_k‖ for one step of ``law`` on the LGVI plant of ``model``.

    l_k and l_{k+1} are computed by eq. (16) of the reference from the states and the exact
    grid positions of the helix, not taken from the law, so a mutant cannot vouch for itself.
    """
    dt = model.dt
    exact = [p.position for p in HELIX.preview(k, dt, 4)]
    here = HELIX.sample(k * dt)
    b = here.position + offset
    v = here.velocity + velocity_offset
    preview = preview_source.preview(k, dt, 3)
    force = law.force(b, v, preview)
    force = getattr(force, 'force', force)
    following = LGVIPlant(model).step(State(b, v), force)
    e0, e1 = b - exact[0], b + dt * v - exact[1]
    b1, v1 = following.position, following.velocity
    e2 = b1 + dt * v1 - exact[2]
    l0 = ref.surface(e0, e1, gains.P, gains.beta, gains.p)
    l1 = ref.surface(e1, e2, gains.P, gains.beta, gains.p)
    contraction = ref.surface_contraction(l0, gains.kappa, gains.p)
    return float(np.linalg.norm(l1 - contraction * l0) / np.linalg.norm(l0))


class _Oracle:
    """The paper-form discrete force of test/paper_form.py as a law."""

    def force(self, b, v, preview):
        return ref.discrete_force(MODEL, GAINS, b, v, *(p.position for p in preview))


def test_real_laws_pass_the_one_step_check():
    assert surface_defect(DiscreteFTSLaw(MODEL, GAINS)) <= 1e-12
    assert surface_defect(_Oracle()) <= 1e-12


MUTANTS = {
    'gravity sign in the controller': lambda: DiscreteFTSLaw(
        VehicleModel(MODEL.mass, MODEL.dt, (0.0, 0.0, -9.81)), GAINS),
    'F = +phi': lambda: NegatedForce(DiscreteFTSLaw(MODEL, GAINS)),
    'exponent 1/p for 1 - 1/p': lambda: DiscreteFTSLaw(MODEL, wrong_exponent(GAINS)),
    'sign of the beta terms (eqs. 16, 27)': lambda: DiscreteFTSLaw(
        MODEL, mutated_gains(GAINS, beta=-GAINS.beta)),
    'sign of kappa in eq. (30)': lambda: DiscreteFTSLaw(
        MODEL, mutated_gains(GAINS, kappa=-GAINS.kappa)),
    'beta and kappa swapped': lambda: DiscreteFTSLaw(
        MODEL, DiscreteGains(GAINS.P, GAINS.kappa, GAINS.beta, GAINS.p)),
    'mass of another vehicle': lambda: DiscreteFTSLaw(
        VehicleModel(4.4, MODEL.dt, MODEL.gravity), GAINS),
}


@pytest.mark.parametrize('name', sorted(MUTANTS))
def test_one_step_check_rejects_mutant(name):
    assert surface_defect(MUTANTS[name]()) > 1e-4


@pytest.mark.parametrize('mode', ['both', 'next'])
def test_one_step_check_rejects_analytic_desired_velocity(mode):
    mutant_preview = AnalyticVelocityPreview(HELIX, mode)
    assert surface_defect(DiscreteFTSLaw(MODEL, GAINS), preview_source=mutant_preview) > 1e-4
