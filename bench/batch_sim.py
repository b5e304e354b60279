"""Batch simulation: vehicle-steps per second of core.batch against the scalar closed loop.

Ours: ``simulate_batch`` over N random vehicles (initial state, mass, gains drawn around the
paper's values as in test/test_batch.py), Δt = 0.01 s, the paper's helix, 200 steps, metrics
only (no time series). Baseline: ``simulate`` (the scalar law and plant, sample by sample)
on vehicles of the same batch, one after each batch run. The rate is N·steps closed-loop
steps (law and plant) over the wall time of the whole call, which also holds the last law
call of every vehicle, the sampling of the reference and the metrics.

Run alone: ``python bench/batch_sim.py [--quick]`` prints the figures as JSON.
"""

from __future__ import annotations

import time

import numpy as np
from common import Figure, median, print_figures

from dftc_ros.core.batch import (
    BatchInitial,
    ContinuousBatchGains,
    DiscreteBatchGains,
    simulate_batch,
    vehicle,
)
from dftc_ros.core.model import VehicleModel
from dftc_ros.core.simulate import simulate
from dftc_ros.core.trajectory import Helix

NAME = 'batch'
TITLE = 'Batch simulation: N vehicles in one numpy closed loop, against the scalar loop'
COMMAND = 'bash .ci/dev bench --only batch'
DT, STEPS = 0.01, 200
MODEL = VehicleModel(4.0, DT, (0.0, 0.0, 9.81))


def batch_inputs(scheme: str, n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    spread = rng.uniform(0.5, 2.0, (4, n))
    if scheme == 'discrete':
        gains = DiscreteBatchGains(4.0 * rng.uniform(0.5, 2.0, (n, 3)), 0.01 * spread[0],
                                   0.009 * spread[1], rng.uniform(1.1, 1.5, n))
    else:
        gains = ContinuousBatchGains(5.0 * rng.uniform(0.5, 2.0, (n, 3)), 0.8 * spread[0],
                                     rng.uniform(1.1, 1.5, n))
    initial = BatchInitial(np.array([1.0, 0.0, 0.0]) + rng.uniform(-1.0, 1.0, (n, 3)),
                           rng.uniform(-0.5, 0.5, (n, 3)))
    return gains, initial, 4.0 * rng.uniform(0.75, 1.25, n)


def rates(scheme: str, n: int, repeats: int) -> tuple[dict, dict]:
    """Vehicle-steps/s of ``repeats`` batch runs and of as many scalar runs, interleaved.

    Each repeat runs the batch once and then one vehicle of it through ``simulate``, so
    that a busy spell of a shared machine slows both alike.
    """
    gains, initial, mass = batch_inputs(scheme, n)
    t_final = STEPS * DT
    ours, theirs = [], []
    for i in range(repeats):
        start = time.perf_counter()
        run = simulate_batch(gains, Helix(), initial, t_final, MODEL, mass=mass)
        ours.append(n * run.steps / (time.perf_counter() - start))
        law, plant, state = vehicle(i % n, gains, initial, MODEL, mass=mass)
        start = time.perf_counter()
        scalar = simulate(law, plant, Helix(), state, t_final)
        theirs.append((scalar.t.size - 1) / (time.perf_counter() - start))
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
                title=f'simulate_batch, {scheme} law, N = {n:,}, median of {repeats} runs',
                baseline_name=f'simulate() of one vehicle of the batch with the scalar '
                              f'{scheme} law, median of {repeats} runs interleaved with ours',
                target='≥ 5 M vehicle-steps/s at N = 10 000' if n == 10_000 else '',
                command=COMMAND,
                details={'vehicles': n, 'steps': STEPS, 'dt_s': DT,
                         'best_M_per_s': rate['best'] / 1e6,
                         'worst_M_per_s': rate['worst'] / 1e6,
                         'diverged_vehicles': rate['diverged'],
                         'equal_to_scalar': 'bit for bit (test/test_batch.py)'}))
    return figures


if __name__ == '__main__':
    print_figures(run, __doc__)
