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
What every benchmark shares: the Figure record, per-call timing, and the machine description.

A benchmark module in bench/ defines ``NAME`` (its key for ``run_all.py --only``), a
one-line ``TITLE`` and ``run(quick: bool) -> list[Figure]``; it measures and never asserts a
speed. Each Figure carries its own baseline, measured in the same run, and the command that
reproduces it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
import gc
import os
import platform
import statistics
import sys
import time

import numpy as np


@dataclass
class Figure:
    """
    One measured figure and its baseline.

    Attributes
    ----------
    name : str
        Key in bench/results.json, e.g. ``law_step_discrete_p50``.
    value, baseline : float
        Ours and the baseline's, both in ``unit``.
    unit : str
        E.g. ``us`` or ``vehicle-steps/s``.
    better : str
        ``lower`` (a time) or ``higher`` (a rate); fixes the sense of ``ratio``.
    title : str
        What is measured, in a few words.
    baseline_name : str
        What the baseline is.
    target : str
        The target of the performance issue, as text (the benchmark does not check it).
    command : str
        The command that reproduces the figure.
    details : dict
        Method and secondary numbers (p99, repeats, spread, sizes).

    """

    name: str
    value: float
    baseline: float
    unit: str
    better: str
    title: str
    baseline_name: str
    target: str
    command: str
    details: dict = field(default_factory=dict)

    @property
    def ratio(self) -> float:
        """
        How many times better than the baseline the value is.

        baseline/value for a time, value/baseline for a rate.
        """
        if self.better == 'lower':
            return self.baseline / self.value
        return self.value / self.baseline

    def as_json(self) -> dict:
        data = asdict(self)
        data['ratio'] = self.ratio
        return data


def per_call_ns(calls, inputs, rounds: int, block: int = 50, warmup: int = 200) -> dict:
    """
    Time each call separately: {label: sorted array of ns per call}.

    ``calls`` is {label: function}. The input sets are taken ``block`` at a time and each
    function runs on the block in turn (a warm loop of its own, as in a control loop), so
    that a busy spell of a shared machine falls on all of them alike; this is repeated
    ``rounds`` times over the inputs. Each call is bracketed by ``time.perf_counter_ns``; the
    bracket's own cost is measured as the label ``timer`` (a function that returns at once)
    and not subtracted. The garbage collector stays on, as in a real loop.

    A preemption by another process lands in a call with a probability that grows with the
    call's length, so on a loaded machine the p99 of a slow baseline grows first.
    """
    def nothing(*args):
        return None

    calls = dict(calls, timer=nothing)
    for function in calls.values():
        for args in inputs[:warmup]:
            function(*args)
    clock = time.perf_counter_ns
    pairs = [(function, []) for function in calls.values()]
    blocks = [inputs[i:i + block] for i in range(0, len(inputs), block)]
    gc.collect()
    for _ in range(rounds):
        for chunk in blocks:
            for function, out in pairs:
                append = out.append
                for args in chunk:
                    start = clock()
                    function(*args)
                    append(clock() - start)
    return {label: np.sort(np.array(out, dtype=float))
            for label, (_, out) in zip(calls, pairs)}


def percentile(sorted_values: np.ndarray, q: float) -> float:
    """Return the q-th (0-100) percentile of already sorted values."""
    return float(np.percentile(sorted_values, q))


def median(values) -> float:
    return float(statistics.median(values))


def _cpu_model() -> str:
    try:
        with open('/proc/cpuinfo') as info:
            for line in info:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """CPU model, cores, Python, numpy, OS, and the load when the benchmarks ran."""
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    return {
        'cpu': _cpu_model(),
        'cores': os.cpu_count(),
        'usable_cores': usable,
        'python': f'{platform.python_implementation()} {platform.python_version()}',
        'numpy': np.__version__,
        'os': f'{platform.system()} {platform.release()}',
        'load_average_1_5_15_min': load,
        'executable': sys.executable,
    }


def print_figures(run, doc: str, argv=None) -> None:
    """Run ``main()`` of a benchmark module: ``[--quick]``, then its figures as JSON."""
    import argparse
    import json
    ap = argparse.ArgumentParser(description=doc.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true')
    figures = run(ap.parse_args(argv).quick)
    print(json.dumps([f.as_json() for f in figures], indent=2, ensure_ascii=False))
