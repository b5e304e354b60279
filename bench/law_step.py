"""Law step: the cost of one φ_k (core only, CPython) against a numpy baseline, p50 and p99.

Ours: ``DiscreteFTSLaw.force_from`` and ``SampledContinuousFTSLaw.force_from`` (a
``ForceCommand`` with its certificate, what ``force()`` and so the controller node get), and
their ``force_tuple`` fast paths (plain tuples); both are the step functions a law builds
when its model, gains or thrust limit is set, so building them is not timed.
Baseline: ``dftc_ros.core.reference``, the same equations written in numpy as the paper
prints them (eq. 27 unrearranged), on the same inputs in the same run. Inputs: 1000 random
sets of five 3-vectors (b, v and the preview) as tuples of floats, uniform in [-1, 1];
the paper's gains, Δt = 0.01 s, m = 4 kg. Every call is timed on its own; the
implementations take turns in blocks of 50 input sets (common.per_call_ns). The p50 is the
headline: a loaded machine inflates the p99 of the slower baseline first.

Limits: the 20× of issue 5 is not reached. Against a 23 µs (discrete) and 15 µs
(continuous) baseline it needs 1.16 µs and 0.77 µs a call, timer included (0.1 µs). What is
left in ``force_tuple`` is the arithmetic of the equations, about 110 (discrete) and 65
(continuous) float operations at 8-10 ns each in CPython 3.11, plus about 0.17 µs to unpack
five 3-vectors and pack the certificate; none can go without changing the rounding, which the
bit-for-bit tests against the previous implementation forbid. Measured and dropped: constants
as default arguments (slower than closure cells), code generated with the constants inlined
(45 ns), skipping zero gravity components (10 ns). What would reach it: a compiled kernel.

Run alone: ``python bench/law_step.py [--quick]`` prints the figures as JSON.
"""

from __future__ import annotations

import random

from common import Figure, per_call_ns, percentile, print_figures

from dftc_ros.core.continuous import ContinuousGains, SampledContinuousFTSLaw
from dftc_ros.core.discrete import DiscreteFTSLaw, DiscreteGains
from dftc_ros.core.model import VehicleModel
from dftc_ros.core.reference import ReferenceContinuousLaw, ReferenceDiscreteLaw

NAME = 'law_step'
TITLE = 'Law step: one φ_k on 3-vectors, CPython, against a numpy implementation'
COMMAND = 'bash .ci/dev bench --only law_step'
TARGETS = {'discrete': 'p50 ≤ 3 µs, ≥ 20× the numpy baseline',
           'continuous': 'p50 ≤ 5 µs, ≥ 20× the numpy baseline'}


def inputs(count: int = 1000, seed: int = 5) -> list:
    rng = random.Random(seed)
    return [tuple(tuple(rng.uniform(-1.0, 1.0) for _ in range(3)) for _ in range(5))
            for _ in range(count)]


def run(quick: bool = False) -> list[Figure]:
    model = VehicleModel(4.0, 0.01, (0.0, 0.0, 9.81))
    discrete_gains, continuous_gains = DiscreteGains(4.0, 0.01, 0.009, 1.2), ContinuousGains(
        5.0, 0.8, 1.2)
    discrete = DiscreteFTSLaw(model, discrete_gains)
    continuous = SampledContinuousFTSLaw(model, continuous_gains)
    calls = {
        'discrete': discrete.force_from,
        'discrete_tuple': discrete.force_tuple,
        'discrete_numpy': ReferenceDiscreteLaw(model, discrete_gains).force_from,
        'continuous': continuous.force_from,
        'continuous_tuple': continuous.force_tuple,
        'continuous_numpy': ReferenceContinuousLaw(model, continuous_gains).force_from,
    }
    data = inputs()
    rounds = 4 if quick else 30
    times = per_call_ns(calls, data, rounds, block=50)
    timer = percentile(times['timer'], 50) / 1000.0
    figures = []
    for scheme in ('discrete', 'continuous'):
        law = 'DiscreteFTSLaw' if scheme == 'discrete' else 'SampledContinuousFTSLaw'
        base = times[f'{scheme}_numpy']
        for label, method in ((scheme, 'force_from'), (f'{scheme}_tuple', 'force_tuple')):
            ours = times[label]
            for q in (50, 99):
                suffix = '' if method == 'force_from' else '_tuple'
                figures.append(Figure(
                    name=f'law_step_{scheme}{suffix}_p{q}',
                    value=percentile(ours, q) / 1000.0,
                    baseline=percentile(base, q) / 1000.0,
                    unit='µs', better='lower',
                    title=f'{law}.{method}, p{q} of one call',
                    baseline_name=f'core.reference {scheme} force (numpy), p{q}',
                    target=TARGETS[scheme] if (method, q) == ('force_from', 50) else '',
                    command=COMMAND,
                    details={'calls': int(ours.size), 'input_sets': len(data),
                             'rounds': rounds, 'block': 50, 'timer_bracket_p50_µs': timer,
                             'gc': 'enabled', 'gains': 'paper (Sec. V)', 'dt_s': 0.01}))
    return figures


if __name__ == '__main__':
    print_figures(run, __doc__)
