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
Batch simulation: vehicle-steps per second of ``simulate`` over N vehicles against one.

Ours: ``core.simulate.simulate`` over N random vehicles held in arrays (initial state (N, 3),
mass (N,), gains β, κ, p (N,) and P (P_r) as full symmetric positive definite (N, 3, 3),
drawn around the paper's values as in test/test_batch.py), Δt = 0.01 s, the paper's helix,
200 steps, metrics only (no time series). Baseline: the same ``simulate`` on one vehicle of
that batch (arrays of shape (3,)), one after each batch run. The rate is N·steps closed-loop
steps (law and plant) over the wall time of the whole call, which also holds the last law
call of every vehicle, the sampling of the reference, the divergence check and the metrics.

Limits: the law step itself (numpy over component-first (3, N) rows, P as (3, 3, N)) is
about two thirds of the time at N = 10 000, a third of it in np.power's three calls; the loop
around it (divergence check, masks, metrics, plant) the rest.

Run alone: ``python bench/batch_sim.py [--quick]`` prints the figures as JSON.
"""

from __future__ import annotations

from pathlib import Path
import sys
import time

from common import Figure, median, print_figures
from dftc_ros.core.laws import (
    ContinuousGains,
    DiscreteFTSLaw,
    DiscreteGains,
    SampledContinuousFTSLaw,
)
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.plant import LGVIPlant
from dftc_ros.core.simulate import simulate
from dftc_ros.core.trajectory import Helix
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
from paper_form import random_spd  # noqa: E402 - the tests' own matrices, from test/

NAME = 'batch'
TITLE = 'Batch simulation: N vehicles in one numpy closed loop, against one vehicle'
COMMAND = 'bash .ci/dev bench --only batch'
DT, STEPS = 0.01, 200
GRAVITY = (0.0, 0.0, 9.81)


def batch_inputs(scheme: str, n: int, seed: int = 1):
    """(law, plant, initial state) of N random vehicles, each with a full SPD P."""
    rng = np.random.default_rng(seed)
    spread = rng.uniform(0.5, 2.0, (4, n))
    if scheme == 'discrete':
        gains = DiscreteGains(random_spd(rng, n, 4.0), 0.01 * spread[0],
                              0.009 * spread[1], rng.uniform(1.1, 1.5, n))
    else:
        gains = ContinuousGains(random_spd(rng, n, 5.0), 0.8 * spread[0],
                                rng.uniform(1.1, 1.5, n))
    initial = State(np.array([1.0, 0.0, 0.0]) + rng.uniform(-1.0, 1.0, (n, 3)),
                    rng.uniform(-0.5, 0.5, (n, 3)))
    model = VehicleModel(4.0 * rng.uniform(0.75, 1.25, n), DT, GRAVITY)
    law = (DiscreteFTSLaw if scheme == 'discrete' else SampledContinuousFTSLaw)(model, gains)
    return law, LGVIPlant(model), initial


def one_vehicle(scheme: str, i: int, law, initial: State):
    """(law, plant, state) of vehicle i of a batch, as one-vehicle arrays."""
    model = VehicleModel(float(law.model.mass[i]), DT, GRAVITY)
    g = law.gains
    if scheme == 'discrete':
        gains = DiscreteGains(g.P[i], g.beta[i], g.kappa[i], g.p[i])
    else:
        gains = ContinuousGains(g.P_r[i], g.kappa_t[i], g.p[i])
    return (type(law)(model, gains), LGVIPlant(model),
            State(initial.position[i], initial.velocity[i]))


def rates(scheme: str, n: int, repeats: int) -> tuple[dict, dict]:
    """
    Vehicle-steps/s of ``repeats`` batch runs and of as many one-vehicle runs, interleaved.

    Each repeat runs the batch once and then one vehicle of it alone, so that a busy spell
    of a shared machine slows both alike.
    """
    law, plant, initial = batch_inputs(scheme, n)
    t_final = STEPS * DT
    ours, theirs = [], []
    for i in range(repeats):
        start = time.perf_counter()
        run = simulate(law, plant, Helix(), initial, t_final, record=False)
        ours.append(n * STEPS / (time.perf_counter() - start))
        single = one_vehicle(scheme, i % n, law, initial)
        start = time.perf_counter()
        simulate(*single[:2], Helix(), single[2], t_final, record=False)
        theirs.append(STEPS / (time.perf_counter() - start))
    return ({'median': median(ours), 'best': max(ours), 'worst': min(ours),
             'repeats': repeats, 'diverged': int(run.diverged.sum())},
            {'median': median(theirs), 'repeats': repeats})


def run(quick: bool = False) -> list[Figure]:
    figures = []
    for scheme in ('discrete', 'continuous'):
        sizes = (10_000,) if scheme == 'continuous' or quick else (1_000, 10_000, 100_000)
        for n in sizes:
            repeats = (3 if quick else 9) if n <= 10_000 else (2 if quick else 3)
            rate, baseline = rates(scheme, n, repeats)
            figures.append(Figure(
                name=f'batch_{scheme}_n{n}', value=rate['median'] / 1e6,
                baseline=baseline['median'] / 1e6, unit='M vehicle-steps/s', better='higher',
                title=f'simulate() of N = {n:,} vehicles, {scheme} law, median of '
                      f'{repeats} runs',
                baseline_name=f'simulate() of one vehicle of the batch, {scheme} law, median '
                              f'of {repeats} runs interleaved with ours',
                target='≥ 5 M vehicle-steps/s at N = 10 000, full SPD P' if n == 10_000
                else '',
                command=COMMAND,
                details={'vehicles': n, 'steps': STEPS, 'dt_s': DT, 'P': 'full SPD (N, 3, 3)',
                         'best_M_per_s': rate['best'] / 1e6,
                         'worst_M_per_s': rate['worst'] / 1e6,
                         'diverged_vehicles': rate['diverged'],
                         'equal_to_scalar': 'bit for bit (test/test_batch.py)'}))
    return figures


if __name__ == '__main__':
    print_figures(run, __doc__)
