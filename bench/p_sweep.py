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
Sweep the FTS exponent p over the three paper cases and write docs/p_sweep.md.

The paper does not state p. This runs the discrete law (offline core, the bundled
config/paper_dt0p*.yaml files with only p changed) for each p, checks the issue's targets,
and also checks the sampled continuous law's targets, since both laws read the same
parameter ``p``. It writes a Markdown report with the table, the p that meet every target,
and the reasoning behind the default.

Usage
-----
    .venv/bin/python bench/p_sweep.py                    # writes docs/p_sweep.md
    .venv/bin/python bench/p_sweep.py --p 1.1 1.2 1.3 --out /tmp/p.md --json /tmp/p.json
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
import time

from dftc_ros.config import scenario_of
from dftc_ros.core.model import norm
from dftc_ros.core.settings import steps_for
from dftc_ros.core.simulate import metrics_of, run_scenario
from dftc_ros.sim.cases import case_params
from dftc_ros.sim.cases import PAPER_CASES as CASES
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_P = tuple(sorted({1.01, 1.02, 1.16, 1.18, 1.22, 1.24, 1.26, 1.28}
                         | {round(x, 2) for x in np.arange(1.05, 1.951, 0.05)}))
HORIZON = 2000          # steps run to find when ‖b̃‖ stays below 1e-9 (beyond t_f too)
ERROR_TARGET = 1e-9     # m, final position error, every case
DV_TARGET = 1e-20       # ΔV_max of the discrete scheme, every case
THRUST_TARGET = 46.0    # N, discrete scheme, Δt = 0.01 (Fig. 1)
CONTINUOUS_FLOOR = 1e-7  # ΔV_max of the sampled continuous scheme, every case
CONTINUOUS_RATIO = 10.0  # its ΔV_max at Δt = 0.1 over Δt = 0.01


def run_case(file_name: str, dt: float, p: float, scheme: str, steps: int):
    """Run the bundled case ``file_name`` (step ``dt``), p and scheme set, ``steps`` long."""
    return run_scenario(scenario_of(case_params(file_name, p=p, scheme=scheme,
                                                t_final=steps * dt)))


def dv_max(run, samples: int) -> float:
    """ΔV_max of eq. (35) over the first ``samples`` samples of a recorded run."""
    metrics, _ = metrics_of(run.t[:samples], run.lyapunov[:samples],
                            run.position_error[:samples], run.force[:samples])
    return float(metrics.dv_max)


def discrete_case(file_name: str, dt: float, t_final: float, p: float) -> dict:
    """
    Table I figures at the paper's t_f, and the step after which ‖b̃_k‖ ≤ 1e-9 for good.

    One run of max(N, HORIZON) steps: its first N + 1 samples are the paper-horizon run.
    """
    n = steps_for(t_final, dt)
    run = run_case(file_name, dt, p, 'discrete', max(n, HORIZON))
    errors = norm(run.position_error)
    thrust = norm(run.force)
    above = np.nonzero(~(errors <= ERROR_TARGET))[0]
    settle = int(above[-1]) + 1 if above.size else 0
    return {
        'steps': n,
        'dV_max': dv_max(run, n + 1),
        'final_position_error': float(errors[n]) if errors.size > n else math.inf,
        'max_thrust': float(thrust[:n + 1].max()),
        'steps_to_1e-9': settle if settle < errors.size else None,
        'diverged': bool(run.diverged),
        'saturated': bool(run.saturated[:n + 1].any()),  # the thrust limit clipped F
    }


def continuous_dv(file_name: str, dt: float, t_final: float, p: float) -> float:
    run = run_case(file_name, dt, p, 'continuous', steps_for(t_final, dt))
    return float(run.metrics.dv_max)


def sweep(values) -> list[dict]:
    rows = []
    for p in values:
        cases = {dt: discrete_case(name, dt, tf, p) for name, dt, tf in CASES}
        continuous = {dt: continuous_dv(name, dt, tf, p) for name, dt, tf in CASES}
        discrete_ok = all(c['dV_max'] <= DV_TARGET and c['final_position_error'] <= ERROR_TARGET
                          and not c['diverged'] for c in cases.values())
        thrust_ok = cases[0.01]['max_thrust'] <= THRUST_TARGET
        continuous_ok = (min(continuous.values()) > CONTINUOUS_FLOOR
                         and continuous[0.1] >= CONTINUOUS_RATIO * continuous[0.01])
        rows.append({'p': p, 'cases': cases, 'continuous_dV_max': continuous,
                     'discrete_ok': discrete_ok, 'thrust_ok': thrust_ok,
                     'continuous_ok': continuous_ok,
                     'all_ok': discrete_ok and thrust_ok and continuous_ok})
    return rows


def deadbeat_error(p: float, beta: float = 0.01, P: float = 4.0) -> float:
    """‖b̃‖ at which s = (b̃ᵀPb̃)^{1-1/p} equals β (P = P·I): where 𝓑 of eq. (17) is 0."""
    return (beta ** (1.0 / (1.0 - 1.0 / p)) / P) ** 0.5


DEFAULT = 1.2           # the default of dftc_ros/core/params.py and of every config
SHOWN = (1.05, 1.1, 1.2, 1.3, 1.5, 1.9)


def tail_exponent(p: float) -> float:
    """Return q of the power-law tail ‖b̃_k‖ ~ k^{-q} below the deadbeat point: 1/(2(1 - 1/p))."""
    return 1.0 / (2.0 * (1.0 - 1.0 / p))


def result_text(rows: list[dict], passing: list[float], default) -> list[str]:
    """Return the conclusion, from the numbers of this sweep."""
    if not passing:
        return ['No p meets every target.']
    text = ['p meeting every target: ' + ', '.join(f'{p:g}' for p in passing)
            + f' (of {len(rows)} tried).', '']
    if default is None:
        return text
    ok = [row for row in rows if row['all_ok']]
    binding = default['cases'][0.05]
    best_error = min(ok, key=lambda row: row['cases'][0.05]['final_position_error'])
    best_steps = min(ok, key=lambda row: row['cases'][0.05]['steps_to_1e-9'])
    verdict = 'meets every target' if default['all_ok'] else '**misses a target**'
    text.append(
        f'The default p = {DEFAULT:g} (`dftc_ros/core/params.py`, every config) {verdict}. '
        f'In the binding case (Δt = 0.05 s, 200 steps) it ends at '
        f'{binding["final_position_error"]:.1e} m, '
        f'{ERROR_TARGET / binding["final_position_error"]:.0f}× under the target, and stays '
        f'below 1e-9 m from step {binding["steps_to_1e-9"]}; at Δt = 0.01 s its peak thrust '
        f'is {default["cases"][0.01]["max_thrust"]:.2f} N. Among the passing p, the smallest '
        f'final error in the binding case is that of p = {best_error["p"]:g}, and the '
        f'earliest settling that of p = {best_steps["p"]:g} (step '
        f'{best_steps["cases"][0.05]["steps_to_1e-9"]} instead of '
        f'{binding["steps_to_1e-9"]}). The band that passes on this grid is '
        f'{min(passing):g} to {max(passing):g}: p = {DEFAULT:g} sits inside it, '
        f'{DEFAULT - min(passing):.2f} above its low end and {max(passing) - DEFAULT:.2f} '
        f'below its high end, and is kept as the default.')
    return text


def certificate_text(rows: list[dict]) -> str:
    """Describe ΔV_max of the discrete scheme over p, apart from the runs the limit clipped."""
    free = [c['dV_max'] for row in rows for c in row['cases'].values() if not c['saturated']]
    clipped = [(row['p'], dt, c['dV_max']) for row in rows for dt, c in row['cases'].items()
               if c['saturated']]
    text = (f'ΔV_max of the discrete scheme stays at rounding level for every p (at most '
            f'{max(free, default=0.0):.1e}, often exactly 0)')
    if clipped:
        text += (' wherever the thrust limit (`max_thrust`, or `thrust_to_weight` times m‖g‖) '
                 'leaves the force alone: the certificate 𝒱_{k+1} = 𝓛² 𝒱_k holds whatever p '
                 'is, and p only decides how fast the errors go. The limit clipped the force '
                 f'in {len(clipped)} runs (p ≥ {min(p for p, _, _ in clipped):g}); there the '
                 'law is not the one of the proof and 𝒱 may rise (ΔV_max up to '
                 f'{max(dv for _, _, dv in clipped):.1e}).')
    else:
        text += (': the certificate 𝒱_{k+1} = 𝓛² 𝒱_k holds whatever p is; p only decides how '
                 'fast the errors go.')
    return text


def continuous_text(rows: list[dict]) -> str:
    """Tell what p does to the sampled continuous scheme, from the numbers of this sweep."""
    unstable = [row['p'] for row in rows if max(row['continuous_dV_max'].values()) >= 1.0]
    tame = [row for row in rows if row['p'] not in unstable]
    low = min(min(row['continuous_dV_max'].values()) for row in tame)
    high = max(max(row['continuous_dV_max'].values()) for row in tame)
    text = (f'The sampled continuous scheme lets 𝒱 grow for every p (ΔV_max from {low:.0e} to '
            f'{high:.0e} for p ≤ {max(row["p"] for row in tame):g}), generally more at larger '
            'Δt')
    if unstable:
        text += (f'; for p ≥ {min(unstable):g} it is badly unstable at every Δt (ΔV_max of '
                 'order 1 to 100) and the growth no longer follows Δt')
    return text + '.'


def k_star(rows: list[dict], p: float, dt: float):
    """Give the step from which ‖b̃_k‖ ≤ 1e-9 m for good, for one p and case; '?' if not swept."""
    row = next((row for row in rows if row['p'] == p), None)
    k = row['cases'][dt]['steps_to_1e-9'] if row else None
    return '?' if row is None else (f'more than {HORIZON}' if k is None else str(k))


def peak_thrust(rows: list[dict], p: float) -> float:
    row = next((row for row in rows if row['p'] == p), None)
    return row['cases'][0.01]['max_thrust'] if row else math.nan


def low_end_text(rows: list[dict]) -> str:
    """Tell the largest p below the passing band, and how many steps it needed at Δt = 0.05 s."""
    passing = [row['p'] for row in rows if row['all_ok']]
    below = [row for row in rows if passing and row['p'] < min(passing)]
    if not below:
        return ''
    row = below[-1]
    k = row['cases'][0.05]['steps_to_1e-9']
    needs = f'more than {HORIZON}' if k is None else str(k)
    return (f': p = {row["p"]:g} needs {needs} steps to stay under 1e-9 m at Δt = 0.05 s, '
            f'but the case has {row["cases"][0.05]["steps"]}')


def _e(x) -> str:
    return 'n/a' if x is None or not math.isfinite(x) else f'{x:.1e}'


def report(rows: list[dict], seconds: float, command: str) -> str:
    passing = [row['p'] for row in rows if row['all_ok']]
    lines = [
        '# Choosing the FTS exponent p',
        '',
        'Generated by `bench/p_sweep.py` (offline core, no ROS); reproduce with',
        '',
        f'    {command}',
        '',
        'The paper leaves p open ("p ∈ ]1, 2[", Lemma 3.2). Each row runs the three paper '
        'cases (config/paper_dt0p01.yaml, paper_dt0p05.yaml, paper_dt0p1.yaml: m = 4 kg, '
        "P = 4 I, β = 0.01, κ = 0.009, helix, b₀ = (1, 0, 0), v₀ = 0, the paper's frame) "
        'with only p changed.',
        '',
        '## Targets (issue 2)',
        '',
        f'- discrete scheme, every case: ΔV_max ≤ {DV_TARGET:g} and final ‖b̃‖ ≤ '
        f"{ERROR_TARGET:g} m at the paper's t_f;",
        f'- discrete scheme, Δt = 0.01 s: max ‖F‖ ≤ {THRUST_TARGET:g} N (Fig. 1);',
        f'- sampled continuous scheme (same p): ΔV_max > {CONTINUOUS_FLOOR:g} in every case '
        f'and ≥ {CONTINUOUS_RATIO:g}× larger at Δt = 0.1 than at 0.01.',
        '',
        '## Discrete scheme',
        '',
        'Per case: ΔV_max / final ‖b̃‖ (m) / max ‖F‖ (N), and the step after which ‖b̃_k‖ '
        f'stays ≤ 1e-9 m ("k*", run on to {HORIZON} steps; the case has N steps).',
        '',
        '| p | Δt = 0.01, N = 500 | k* | Δt = 0.05, N = 200 | k* | Δt = 0.1, N = 300 | k* '
        '| continuous ok | all targets |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for row in rows:
        cells = [f'{row["p"]:.2f}']
        for dt in (0.01, 0.05, 0.1):
            c = row['cases'][dt]
            thrust = f'{c["max_thrust"]:.1f}'
            if dt == 0.01 and not row['thrust_ok']:
                thrust = f'**{thrust}**'
            error = _e(c['final_position_error'])
            if c['final_position_error'] > ERROR_TARGET:
                error = f'**{error}**'
            dv = _e(c['dV_max'])
            if c['dV_max'] > DV_TARGET:
                dv = f'**{dv}**'
            cells.append(f'{dv} / {error} / {thrust}')
            k = c['steps_to_1e-9']
            cells.append(f'> {HORIZON}' if k is None else str(k))
        cells.append('yes' if row['continuous_ok'] else '**no**')
        cells.append('**yes**' if row['all_ok'] else 'no')
        lines.append('| ' + ' | '.join(cells) + ' |')
    lines += [
        '',
        'Bold marks a missed target. ΔV_max = 0 means 𝒱_k never increased (eq. 35).',
        '',
        '## Sampled continuous scheme, same p',
        '',
        '| p | ΔV_max, Δt = 0.01 | Δt = 0.05 | Δt = 0.1 | ratio 0.1 / 0.01 |',
        '|---|---|---|---|---|',
    ]
    for row in rows:
        c = row['continuous_dV_max']
        lines.append(f'| {row["p"]:.2f} | {_e(c[0.01])} | {_e(c[0.05])} | {_e(c[0.1])} | '
                     f'{c[0.1] / c[0.01]:.1f} |')
    default = next((row for row in rows if row['p'] == DEFAULT), None)
    lines += ['', '## Result', '']
    lines += result_text(rows, passing, default)
    lines += [
        '',
        '## Why p matters, and why the Δt = 0.05 s case binds',
        '',
        'On the manifold l_k = 0 the position error obeys b̃_{k+1} = 𝓑 b̃_k with '
        '𝓑 = (s − β)/(s + β), s = (b̃_kᵀPb̃_k)^{1−1/p} (eq. 17); l_k itself obeys '
        'l_{k+1} = 𝓛 l_k, the same form in κ and (l_kᵀl_k)^{1−1/p} (eq. 30), and reaches '
        'the manifold first. Three regimes follow:',
        '',
        '- **s ≫ β (large error).** 𝓑 ≈ 1 − 2β/s: the error shrinks by the fraction 2β/s '
        'per step. With p near 1 the exponent 1 − 1/p is near 0, so s ≈ 1 whatever the '
        'error, and the decay stays a plain geometric one of about 2β = 2 % per step nearly '
        f'all the way down: {k_star(rows, 1.01, 0.01)} steps from 1 m to 1e-9 m at p = 1.01 '
        '(k*, Δt = 0.01 s). A larger p '
        'makes s fall with the error, so 𝓑 strengthens as the error shrinks: the '
        'finite-time behaviour.',
        '- **s = β (the deadbeat point).** 𝓑 = 0: one step removes the error. For P = 4 I '
        'this happens at ‖b̃‖ = ½ β^{1/(2(1−1/p))}:',
        '',
        '| p | ' + ' | '.join(f'{p:g}' for p in SHOWN) + ' |',
        '|---|' + '---|' * len(SHOWN),
        '| ‖b̃‖ at s = β (m) | ' + ' | '.join(f'{deadbeat_error(p):.0e}' for p in SHOWN) + ' |',
        '| tail ‖b̃_k‖ ~ k^(−q), q | ' + ' | '.join(f'{tail_exponent(p):.2g}' for p in SHOWN)
        + ' |',
        '',
        '- **s < β (small error).** 𝓑 ≈ −(1 − 2s/β): the error flips sign every step and '
        'shrinks only by the fraction 2s/β, which itself vanishes with the error. The decay '
        'is then a power law, ‖b̃_k‖ ~ k^{−q} with q = 1/(2(1 − 1/p)) (last row above): '
        f'k^{{−{tail_exponent(1.2):.2g}}} for p = 1.2 but k^{{−{tail_exponent(1.5):.2g}}} for '
        f'p = 1.5 and k^{{−{tail_exponent(1.9):.2g}}} for p = 1.9. A large p therefore puts '
        'the deadbeat point at large errors (0.5 mm and more for p ≥ 1.5) and then crawls: '
        'the final errors of 1e-8 to 1e-5 m in the table. (Lemma 3.1 still holds: 𝒱 falls '
        'every step. It is just slow.)',
        '',
        'So p close to 1 is slow while the error is large, and p close to 2 is slow once it '
        'is small. Around p = 1.2 the two balance: the deadbeat point sits near 1e-6 m and is '
        'reached within a couple of hundred steps, and the k^{−3} tail then needs only a few '
        'tens of steps more to reach 1e-11 m.',
        '',
        'None of this involves Δt: 𝓑 and 𝓛 are functions of the errors alone, so the '
        'discrete closed loop converges in a number of **steps** that depends little on Δt '
        '(the k* columns; Δt only enters through l_0, via ṽ_0 Δt, and through how far the '
        "helix turns per step). The paper's cases give N = 500 (Δt = 0.01 s, t_f = 5 s), "
        '200 (0.05 s, 10 s) and 300 (0.1 s, 30 s) steps, so the Δt = 0.05 s case, with the '
        'fewest steps, is the one that decides the low end of the band' + low_end_text(rows)
        + '.',
        '',
        'The thrust target of the Δt = 0.01 s case fails at both ends, for two reasons. For '
        'p ≤ 1.1 the error is still a centimetre or more at t ≈ 2 s, where the helix needs '
        'its largest thrust (‖a_d‖ is largest at t = 0, 1, 2, ... s, and m ‖a_d − g‖ = '
        f'{4.0 * math.hypot(9.81, 0.6 * math.pi ** 2):.2f} N there); the correction on top '
        'passes 46 N. For larger p the l-loop has its own deadbeat point, '
        '‖l‖ = κ^{1/(2(1−1/p))}, at a larger ‖l‖ and removes a larger share of l_0 in the '
        'first steps: the peak moves to the first samples and grows '
        f'({peak_thrust(rows, 1.5):.0f} N for p = 1.5).',
        '',
        certificate_text(rows) + ' ' + continuous_text(rows),
        '',
        f'_{len(rows)} values of p × 3 cases × 2 schemes in {seconds:.0f} s._',
        '',
    ]
    return '\n'.join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--p', type=float, nargs='+', default=list(DEFAULT_P),
                    help='values of p to run (default: 1.01 ... 1.95)')
    ap.add_argument('--out', default=str(ROOT / 'docs' / 'p_sweep.md'),
                    help='Markdown report (default docs/p_sweep.md)')
    ap.add_argument('--json', help='also write the rows as JSON here')
    args = ap.parse_args(argv)
    bad = [p for p in args.p if not 1.0 < p < 2.0]
    if bad:
        print(f'p_sweep: error: p must be in (1, 2), got {bad}', file=sys.stderr)
        return 2
    start = time.perf_counter()
    rows = sweep(sorted(set(args.p)))
    seconds = time.perf_counter() - start
    command = '.venv/bin/python bench/p_sweep.py' + (
        '' if sorted(set(args.p)) == list(DEFAULT_P) else
        ' --p ' + ' '.join(f'{p:g}' for p in sorted(set(args.p))))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(report(rows, seconds, command))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2, default=str) + '\n')
    for row in rows:
        print(f'p = {row["p"]:.2f}: ' + ('meets every target' if row['all_ok'] else 'misses'))
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
