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
Law step: the cost of one φ_k (core only, CPython), p50 and p99; information only.

Ours: ``DiscreteFTSLaw.force`` and ``SampledContinuousFTSLaw.force`` (a ``LawOutput``: the
force and its certificate, what the controller node gets), on one vehicle (arrays of shape
(3,)). Baseline, for information: the test oracle ``test/paper_form.py``, the same equations
written with numpy as the paper prints them (eq. 27 unrearranged, the force only, no
certificate, no limits), on the same inputs in the same run. Inputs: 1000 random sets of five
3-vectors (b, v and the preview positions) as numpy arrays, uniform in [-1, 1]; the paper's
gains, Δt = 0.01 s, m = 4 kg. Every call is timed on its own; the implementations take turns
in blocks of 50 input sets (common.per_call_ns). The p50 is the headline: a loaded machine
inflates the p99 first.

Limits: there is no target. The law is written once, in numpy over component-first arrays
(3, ...), so that one vehicle and N vehicles run the same arithmetic (docs/model.md); on one
vehicle that costs numpy's per-call overhead (some tenths of a µs) on each of its several
tens of array operations (one vehicle's output limits are applied in Python floats, the same
operations: test_core_limits.py). At 100 Hz, 40 µs a step is 0.4 % of a core.

Run alone: ``python bench/law_step.py [--quick]`` prints the figures as JSON.
"""

from __future__ import annotations

from pathlib import Path
import sys

from common import Figure, per_call_ns, percentile, print_figures
from dftc_ros.core.laws import (
    ContinuousGains,
    DiscreteFTSLaw,
    DiscreteGains,
    SampledContinuousFTSLaw,
)
from dftc_ros.core.model import VehicleModel
from dftc_ros.core.trajectory import ReferencePoint
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test'))
import paper_form  # noqa: E402 - the test oracle lives in test/

NAME = 'law_step'
TITLE = 'Law step: one φ_k of one vehicle, CPython and numpy, against the paper-form oracle'
COMMAND = 'bash .ci/dev bench --only law_step'


def inputs(count: int = 1000, seed: int = 5) -> list:
    """(b, v, (d0, d1, d2)) sets of numpy 3-vectors, uniform in [-1, 1]."""
    rng = np.random.default_rng(seed)
    return [tuple(rng.uniform(-1.0, 1.0, (5, 3))) for _ in range(count)]


def run(quick: bool = False) -> list[Figure]:
    model = VehicleModel(4.0, 0.01, (0.0, 0.0, 9.81))
    discrete_gains = DiscreteGains(4.0, 0.01, 0.009, 1.2)
    continuous_gains = ContinuousGains(5.0, 0.8, 1.2)
    discrete = DiscreteFTSLaw(model, discrete_gains)
    continuous = SampledContinuousFTSLaw(model, continuous_gains)
    zero = np.zeros(3)
    data = [(b, v, tuple(ReferencePoint(d, zero, zero) for d in ds), ds)
            for b, v, *ds in inputs()]
    calls = {
        'discrete': lambda b, v, preview, ds: discrete.force(b, v, preview),
        'discrete_paper_form': lambda b, v, preview, ds: paper_form.discrete_force(
            model, discrete_gains, b, v, *ds),
        'continuous': lambda b, v, preview, ds: continuous.force(b, v, preview[:1]),
        'continuous_paper_form': lambda b, v, preview, ds: paper_form.continuous_force(
            model, continuous_gains, b, v, ds[0], zero, zero),
    }
    rounds = 4 if quick else 30
    times = per_call_ns(calls, data, rounds, block=50)
    timer = percentile(times['timer'], 50) / 1000.0
    figures = []
    for scheme in ('discrete', 'continuous'):
        law = 'DiscreteFTSLaw' if scheme == 'discrete' else 'SampledContinuousFTSLaw'
        ours, base = times[scheme], times[f'{scheme}_paper_form']
        for q in (50, 99):
            figures.append(Figure(
                name=f'law_step_{scheme}_p{q}',
                value=percentile(ours, q) / 1000.0,
                baseline=percentile(base, q) / 1000.0,
                unit='µs', better='lower',
                title=f'{law}.force, p{q} of one call',
                baseline_name=f'test/paper_form.py {scheme}_force (the paper-form oracle, '
                              f'force only), p{q}; for information',
                target='', command=COMMAND,
                details={'calls': int(ours.size), 'input_sets': len(data),
                         'rounds': rounds, 'block': 50, 'timer_bracket_p50_µs': timer,
                         'gc': 'enabled', 'gains': 'paper (Sec. V)', 'dt_s': 0.01}))
    return figures


if __name__ == '__main__':
    print_figures(run, __doc__)
