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
The comparison of docs/comparison.md: every controller on rotorpy's quadrotor, offline.

``python -m dftc_ros.sim.compare --out docs/comparison`` flies each controller of
``quadrotor.CONTROLLERS`` through each case of ``quadrotor.CASES`` at each Δt of ``DTS``
(core + rotorpy in one process, one worker process per CPU), and writes
``comparison.json`` (every run), the figures and ``docs/comparison.md`` (the table, with
the command that made it). ``--quick`` flies a small subset in seconds, for the tests.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
import json
import os
from pathlib import Path
import shlex
import sys
import time

from dftc_ros.sim.quadrotor import CASES, CONTROLLERS, controllers, fly, FTS_GAINS
import numpy as np

#: The controller periods Δt flown, s.
DTS = (0.002, 0.005, 0.01, 0.02, 0.05, 0.1)
#: Which controllers fly which case: the study of the FTS gains on the helix only.
PLAN = {
    'helix': tuple(CONTROLLERS),
    'hover_step': ('discrete FTS, per-second gains', 'discrete FTS, paper β κ',
                   'sampled continuous FTS', 'SE3Control (rotorpy)', 'PX4-style P/PID cascade',
                   "discrete FTS, the cascade's limits", 'SE3Control, reference Δt ahead',
                   'PX4-style cascade, reference Δt ahead'),
    'helix_wind': ('discrete FTS, per-second gains', 'sampled continuous FTS',
                   'SE3Control (rotorpy)', 'PX4-style P/PID cascade'),
    'helix_dryden': ('discrete FTS, per-second gains', 'sampled continuous FTS',
                     'SE3Control (rotorpy)', 'PX4-style P/PID cascade'),
}
#: ``--quick``: two Δt, two controllers, a 2 s helix.
QUICK = {'dts': (0.01, 0.05), 'plan': {'helix': ('discrete FTS, per-second gains',
                                                 'SE3Control (rotorpy)')}, 't_final': 2.0}
CASE_TITLES = {'helix': 'helix', 'hover_step': 'hover, 1 m + 0.5 m step at t = 1 s',
               'helix_wind': 'helix, constant 2 m/s wind along x',
               'helix_dryden': 'helix, Dryden gusts'}


def _fly(job):
    controller, case, dt, t_final = job
    case = CASES[case] if t_final is None else replace(CASES[case], t_final=t_final)
    return fly(controllers([controller])[0], case, dt)


def run(dts=DTS, plan=None, t_final=None, jobs=None):
    """Every flight of ``plan`` ({case: controllers}) at every Δt: a list of ``Flight``."""
    plan = PLAN if plan is None else plan
    work = [(c, case, dt, t_final) for case, names in plan.items() for c in names
            for dt in dts]
    jobs = jobs or os.cpu_count() or 1
    if jobs == 1:
        return [_fly(job) for job in work]
    with ProcessPoolExecutor(jobs) as pool:
        return list(pool.map(_fly, work))


def _mm(value):
    return '—' if value is None else f'{value * 1000:.1f}'


def table(flights) -> str:
    """Return the markdown tables, one per case."""
    lines = []
    for case in dict.fromkeys(f.case for f in flights):
        lines += [f'### {CASE_TITLES.get(case, case)}', '',
                  '| controller | Δt (s) | RMS ‖b̃‖ (mm) | max ‖b̃‖ (mm) | max thrust (N) | '
                  'saturated (s) | diverged | ΔV_max |', '|---|---|---|---|---|---|---|---|']
        for f in (f for f in flights if f.case == case):
            dv = '—' if f.dv_max is None else f'{f.dv_max:.2e}'
            div = f'**yes**, {f.reason.split(":")[0]}' if f.diverged else 'no'
            lines.append(f'| {f.controller} | {f.dt:g} | {_mm(f.rms_error)} | '
                         f'{_mm(f.max_error)} | {f.max_thrust:.1f} | {f.time_saturated:.2f} | '
                         f'{div} | {dv} |')
        lines.append('')
    return '\n'.join(lines)


def targets(flights) -> list[str]:
    """Return the issue's targets for the chosen FTS gains, each judged from the flights."""
    fts, se3 = 'discrete FTS, per-second gains', 'SE3Control (rotorpy)'
    by = {(f.controller, f.case, f.dt): f for f in flights}
    out = []

    def rms(c, case, dt):
        f = by.get((c, case, dt))
        return None if f is None or f.diverged else f.rms_error
    small = [dt for dt in DTS if dt <= 0.01 and (fts, 'helix', dt) in by]
    if small:
        worst = max((rms(fts, 'helix', dt) or np.inf) for dt in small)
        out.append(f'helix RMS ≤ 10 mm at Δt ≤ 0.01 s: worst {worst * 1000:.1f} mm — '
                   f'{"met" if worst <= 0.01 else "NOT met"}')
    if (fts, 'helix', 0.05) in by:
        value = rms(fts, 'helix', 0.05) or np.inf
        out.append(f'helix RMS ≤ 30 mm at Δt = 0.05 s: {value * 1000:.1f} mm — '
                   f'{"met" if value <= 0.03 else "NOT met"}')
    band = [f for f in flights if f.controller == fts and 0.002 <= f.dt <= 0.05]
    if band:
        lost = [f'{f.case} {f.dt:g}' for f in band if f.diverged]
        out.append('never diverges for Δt ∈ [0.002, 0.05] s: '
                   + ('met' if not lost else 'NOT met (' + ', '.join(lost) + ')'))
    beaten = []
    for case in ('helix', 'helix_wind', 'helix_dryden'):
        for dt in DTS:
            if 0.002 <= dt <= 0.05 and (fts, case, dt) in by and (se3, case, dt) in by:
                a, b = rms(fts, case, dt), rms(se3, case, dt)
                if a is None or (b is not None and a >= b):
                    beaten.append(f'{case} {dt:g}')
    if any(f.controller == se3 for f in flights):
        out.append('beats SE3Control at every Δt ∈ [0.002, 0.05] s, with and without wind: '
                   + ('met' if not beaten else 'NOT met (' + ', '.join(beaten) + ')'))
    return out


def plots(flights, out: Path) -> list[str]:
    """RMS against Δt per case, and the helix error over time; returns the file names."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    names = []
    colour = {c: f'C{i}' for i, c in enumerate(CONTROLLERS)}    # one colour per controller
    cases = list(dict.fromkeys(f.case for f in flights))
    fig, axes = plt.subplots(1, len(cases), figsize=(4.2 * len(cases), 3.8), squeeze=False)
    for ax, case in zip(axes[0], cases):
        for c in dict.fromkeys(f.controller for f in flights if f.case == case):
            runs = [f for f in flights if f.case == case and f.controller == c]
            ok = [f for f in runs if not f.diverged]
            ax.loglog([f.dt for f in ok], [f.rms_error for f in ok], 'o-', label=c,
                      color=colour.get(c))
            lost = [f.dt for f in runs if f.diverged]
            if lost:
                ax.plot(lost, [LOST_MARK] * len(lost), 'x', color=colour.get(c), ms=9)
        ax.axhline(0.01, color='k', lw=0.6, ls=':')
        ax.axhline(0.03, color='k', lw=0.6, ls='--')
        ax.set_title(CASE_TITLES.get(case, case), fontsize=9)
        ax.set_xlabel('Δt (s)')
        ax.set_ylim(3e-5, 3.0)
        ax.grid(True, which='both', lw=0.3)
    axes[0][0].set_ylabel('RMS ‖b̃‖ over the second half (m); × diverged')
    handles = {h.get_label(): h for ax in axes[0] for h in ax.get_lines() if
               not h.get_label().startswith('_')}
    axes[0][0].legend(handles.values(), handles.keys(), fontsize=7, loc='upper left')
    fig.tight_layout()
    fig.savefig(out / 'rms_vs_dt.png', dpi=110)
    plt.close(fig)
    names.append('rms_vs_dt.png')
    shown = [f for f in flights if f.case == 'helix' and f.dt in (0.002, 0.01, 0.05)]
    if shown:
        dts = sorted({f.dt for f in shown})
        fig, axes = plt.subplots(1, len(dts), figsize=(4.6 * len(dts), 3.6), squeeze=False,
                                 sharey=True)
        for ax, dt in zip(axes[0], dts):
            for f in (f for f in shown if f.dt == dt):
                ax.semilogy(f.series['t'], np.maximum(f.series['error'], 1e-5), lw=0.9,
                            label=f.controller + (' (diverged)' if f.diverged else ''),
                            color=colour.get(f.controller))
            ax.set_title(f'helix, Δt = {dt:g} s', fontsize=9)
            ax.set_xlabel('t (s)')
            ax.set_ylim(1e-3, 5.0)
            ax.grid(True, which='both', lw=0.3)
        axes[0][0].set_ylabel('‖b̃‖ (m)')
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / 'helix_error.png', dpi=110)
        plt.close(fig)
        names.append('helix_error.png')
    return names


#: Where a diverged run is drawn on the RMS plot, m.
LOST_MARK = 2.0


def write(flights, out: Path, doc: Path | None, command: str, seconds: float) -> None:
    """comparison.json and the figures into ``out``; the markdown into ``doc`` if given."""
    out.mkdir(parents=True, exist_ok=True)
    (out / 'comparison.json').write_text(json.dumps(
        {'command': command, 'seconds': round(seconds, 1),
         'fts_gains': {'beta_rate': FTS_GAINS.beta_rate, 'kappa_rate': FTS_GAINS.kappa_rate,
                       'p': FTS_GAINS.p, 'P': FTS_GAINS.base.P},
         'flights': [f.summary() for f in flights]}, indent=1, ensure_ascii=False) + '\n')
    figures = plots(flights, out)
    if doc is None:
        return
    rel = os.path.relpath(out, doc.parent)
    text = DOC.format(
        command=command, seconds=seconds / 60.0, table=table(flights),
        targets='\n'.join(f'- {t}' for t in targets(flights)),
        figures='\n\n'.join(f'![{n}]({rel}/{n})' for n in figures),
        kappa_rate=FTS_GAINS.kappa_rate, json=f'{rel}/comparison.json', dryden=_dryden(),
        ros_case=ros_case_text(out))
    doc.write_text(text)


def ros_case(out: Path, doc: Path, command: str) -> dict:
    """
    Fly the bundled rotorpy case through the ROS nodes and offline; record and compare them.

    ``dftc_sim --plant rotorpy`` (``config/rotorpy_helix.yaml``: rotorpy_plant in lockstep
    on /clock, fts_controller on its timer) against :func:`quadrotor.rotorpy_run`, sample by
    sample; the result goes to ``out/ros_case.json`` and its section of ``doc``.
    """
    from dftc_ros.config import load_params
    from dftc_ros.sim.cases import config_dir
    from dftc_ros.sim.orchestrate import ros_run
    from dftc_ros.sim.quadrotor import rotorpy_run
    params = load_params(config_dir() / 'rotorpy_helix.yaml')
    import tempfile
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix='dftc_ros_case-') as scratch:  # bag, logs
        ros = ros_run(params, scratch, quiet=True, timeout=300, plant='rotorpy_plant')
    wall = time.perf_counter() - start
    offline, flight = rotorpy_run(params)
    error = np.linalg.norm(ros.position_error, axis=1)
    after = ros.t >= 5.0 - 1e-9
    result = {
        'command': command, 'samples': int(ros.t.size), 'wall_time_s': round(wall, 1),
        't_final': float(ros.t_final),
        'max_position_difference_m': float(np.max(np.abs(ros.position - offline.position))),
        'max_velocity_difference_m_s': float(np.max(np.abs(ros.velocity - offline.velocity))),
        'max_force_difference_N': float(np.max(np.abs(ros.force - offline.force))),
        'rms_error_m': float(np.sqrt(np.mean(error[after] ** 2))),
        'offline_rms_error_m': flight.rms_error, 'dv_max': float(ros.metrics.dv_max),
        'max_thrust_N': float(ros.metrics.max_thrust)}
    (out / 'ros_case.json').write_text(json.dumps(result, indent=1) + '\n')
    text = doc.read_text()
    head, rest = text.split('<!-- ros-case:begin -->\n')
    _, tail = rest.split('<!-- ros-case:end -->')
    doc.write_text(head + '<!-- ros-case:begin -->\n' + ros_case_text(out)
                   + '\n<!-- ros-case:end -->' + tail)
    return result


def ros_case_text(out: Path) -> str:
    """Return the section on the case flown through ROS, from ``out/ros_case.json``."""
    path = out / 'ros_case.json'
    if not path.exists():
        return ('## One case through ROS\n\nNot run yet: `python -m dftc_ros.sim.compare '
                '--ros-case`.')
    r = json.loads(path.read_text())
    return f"""## One case through ROS

Written by `{r['command']}`. The helix case above at Δt = 0.01 s with the
discrete law and the paper's gains, flown by the nodes as separate processes over DDS:
`dftc_sim --plant rotorpy` (`config/rotorpy_helix.yaml`): `rotorpy_plant` in lockstep
(rotorpy integrating at 2 ms, odometry at 500 Hz with its own stamps, attitude and
body-frame twist, /clock at the ticks), `fts_controller` with `sampling: timer` under that
/clock (its first tick is t_1 = 0.01 s; the vehicle gets the hover thrust before),
`trajectory_publisher` on /clock, the bag recorded and read back. Compared sample by sample
with the same loop offline (`quadrotor.rotorpy_run`), k = 1 ... {r['samples']}:

| | through ROS |
|---|---|
| max position difference from offline | {r['max_position_difference_m']:.2g} m |
| max velocity difference | {r['max_velocity_difference_m_s']:.2g} m/s |
| max force difference | {r['max_force_difference_N']:.2g} N |
| RMS ‖b̃‖ over t ≥ 5 s | {r['rms_error_m'] * 1e3:.2f} mm \
(offline {r['offline_rms_error_m'] * 1e3:.2f} mm) |
| ΔV_max, max ‖F‖ | {r['dv_max']:.3g}, {r['max_thrust_N']:.2f} N |
| wall time | {r['wall_time_s']:g} s for {r['t_final']:g} s |

The differences are the rounding of the body-frame twist (R(q)ᵀv out, R(q) back in): the
controller's prediction of the odometry to its tick is exact here (the odometry is stamped at
the tick, τ = 0), and the tick reads the odometry sent before /clock moved
(`fts_controller.take_queued_odometry`; DDS does not promise the order of two topics, so
this rests on their arriving in the order sent, as in every run here).
test/test_rotorpy_ros.py holds this to 1e-9 m on a 3 s run."""


def _dryden() -> str:
    """Tell what the Dryden case's gust is, measured on its series."""
    case = CASES['helix_dryden']
    wind = case.wind
    gust = wind.series(case.t_final)

    def v(x):
        return '(' + ', '.join(f'{float(e):.3g}' for e in x) + ')'
    return (f'(mean {v(wind.mean)} m/s, σ parameter {v(wind.sigma)}, altitude '
            f'{wind.altitude:g} m, seed {wind.seed}; rotorpy does not scale its noise with the '
            f"step, so σ is not the gusts' spread: over the {case.t_final:g} s they have a "
            f'standard deviation of {v(gust.std(0))} m/s and peaks of '
            f'{v(np.abs(gust).max(0))} m/s; the same gust for every run)')


DOC = """# The FTS laws, SE(3) and a PX4-style cascade on rotorpy's quadrotor

Written by `{command}` ({seconds:.1f} min on this machine); every figure and number below is
from that run, the full record in [`comparison.json`]({json}). Do not edit by hand.

**Set-up.** rotorpy 3.0.0's `Multirotor` with the AscTec Hummingbird parameters it ships
(0.5 kg, motors τ = 5 ms, rotor speed ≤ 1500 rad/s so ≤ 50.1 N collective thrust, drag and
translational lift on), driven through its `cmd_acc` abstraction (mass-normalised thrust
vector; its own attitude PD loop, kp_att = 544, kd_att = 46.6, runs at every integration
step) and integrated with rotorpy's RK45 at steps ≤ 2 ms that divide Δt
(`dftc_ros/sim/quadrotor.py`). Each controller reads the true position and velocity at its
ticks t_k = kΔt (idealised odometry) and gives an acceleration setpoint held until t_{{k+1}}.
All fly through the same `cmd_acc` path, so they share the attitude loop. Every run lasts
10 s; the errors are over its second half (t ≥ 5 s). The paper's helix
b_d = (0.4 sin πt, 0.6 cos πt, 0.4 t) m is flown unscaled (on a 0.5 kg vehicle it needs
5.9 m/s² sideways, 31° of tilt, 5.7 N), from b_0 = (1, 0, 0) m at rest, as in the paper.
The hover case starts on its setpoint (0, 0, 0) m, which steps to (1, 0, 0.5) m at t = 1 s.
Wind: rotorpy's `ConstantWind` (2, 0, 0) m/s, and its `DrydenWind` {dryden}.

**Controllers.**
- *discrete FTS, per-second gains*: the paper's law (`core.laws.DiscreteFTSLaw`, P = 4,
  p = 1.2) with β = beta_rate·Δt, κ = kappa_rate·Δt^(3−2/p), beta_rate = 1.0 /s,
  kappa_rate = {kappa_rate:.2f} (`quadrotor.PerSecondGains`): at Δt = 0.01 s these are the
  paper's β = 0.01, κ = 0.009. The package's default limits: ‖F‖ ≤ 2 × the weight
  (9.81 N), 45° of tilt, at least 0.1 × the weight against gravity, the vertical first
  (docs/model.md, "Output limits"); every FTS row flies them but the next.
- *discrete FTS, the cascade's limits*: the same law held as the cascade is: 45° of tilt and
  no thrust limit but the rotors' 50.1 N.
- *discrete FTS, kappa_rate 0.9 / 0.45*: β and κ both ∝ Δt (the rule first tried, rejected by
  this study: `PerSecondGains(..., linear_kappa=True)`) at 1.0/0.9 (the paper's gains at
  0.01 s) and 0.5/0.45.
- *discrete FTS, paper β κ*: β = 0.01, κ = 0.009 at every Δt.
- *sampled continuous FTS*: the reconstruction of docs/model.md §4, P_r = 5, κ_t = 0.8.
- *SE3Control (rotorpy)*: rotorpy's geometric controller, default gains (kp_pos = (6.5,
  6.5, 15), kd_pos = (4, 4, 9)), given the full flat outputs (yaw 0); its `cmd_acc` output.
- *PX4-style P/PID cascade*: `quadrotor.CascadeController`, PX4 v1.14's defaults: position
  P (0.95, 0.95, 1.0) /s, velocity P (1.8, 1.8, 4.0) /s, I (0.4, 0.4, 2.0) /s², D (0.2,
  0.2, 0) on the measured acceleration, integral clamped at 3 m/s², feed-forward of v_d and
  a_d, tilt ≤ 45°.
- *SE3Control, reference Δt ahead* and *PX4-style cascade, reference Δt ahead*: the same two
  given the reference one tick ahead (at t_k + Δt, where the discrete law aims b_{{k+1}}; it
  reads b^d_{{k+1}} and b^d_{{k+2}}, eq. 4), so that none of them meets a jump of the
  reference later than the law does.

**What favours the discrete law here.** It reads the reference two ticks ahead (b^d_{{k+1}},
b^d_{{k+2}}): on the hover step it starts acting up to 2Δt before the jump (0.1 s at
Δt = 0.05 s), where SE3Control and the cascade see the jump when it happens; the *reference
Δt ahead* rows take most of that away. Its gains (β, κ, p) were chosen on this helix
(docs/p_sweep.md, this page's gain study), while SE3Control and the cascade fly their
defaults. Its thrust limit (2 × the weight) is tighter than the cascade's (the rotors'); the
*cascade's limits* row flies it with the cascade's.

Columns: RMS and max ‖b̃‖ over t ≥ 5 s; max thrust = the largest commanded m‖a − g‖;
saturated = time during which rotorpy clipped a rotor-speed command to [0, 1500] rad/s;
diverged = ‖b̃‖ > 5 m, speed > 50 m/s, rotorpy refusing the command or the controller giving
up, an ERROR status or its failsafe (the run stops there; marked, not dropped); ΔV_max =
eq. (35) on the law's own 𝒱_k (FTS laws only; the rotorpy plant is not the LGVI model the
certificate is proved on, so it is not ~1e-26 here).

## Targets (issue 11, item 5)

{targets}

## What it shows

- **The gains per second.** β = beta_rate·Δt keeps the b̃-loop's rate, but κ acts on
  l_k = Δt·λ_k (λ_k in m/s, eq. 16) and 𝓛 of eq. (30) compares it with
  σ = (l_kᵀl_k)^(1−1/p) ∝ Δt^(2−2/p); with κ = kappa_rate·Δt the l-loop's rate
  per second still grows as Δt^−(2−2/p) when Δt shrinks (×2.9 from 50 ms to 2 ms at
  p = 1.2). So no one pair (beta_rate, kappa_rate) of that rule meets the targets:
  1.0/0.9 (the paper's gains at 0.01 s) gives 14.5 mm at 2 ms (its rotors clipped for 2.9 s
  of the 10; under the rotors' 50.1 N alone, before the default limits, it oscillated at
  1.3 m) and 30 mm at 50 ms; 0.5/0.45 is good at 2 ms (7.5 mm) and gives 72 mm at 50 ms.
  κ = kappa_rate·Δt^(3−2/p) keeps the l-loop's rate too, and the paper's own gains at
  0.01 s, carried so to every Δt, meet every target without tuning. That is the rule of the
  controller's `beta_rate`, `kappa_rate` (`core.laws.discrete_gains_of`: `-p beta_rate:=1.0
  -p kappa_rate:=4.18`).
- **The paper's raw β, κ** are good only near the Δt they were chosen for (7.9 mm at 0.01 s):
  at 2-5 ms the loop is too fast for the attitude loop (an oscillation of 0.24-1.26 m on the
  thrust limit; 0.83 m on the hover step at 2 ms), at 50-100 ms too slow (0.7-1.7 m).
- **Wind.** The FTS law has no integral action, but its gain grows as the error shrinks
  (β/s_k with s_k = (b̃ᵀPb̃)^(1−1/p)), so a steady 2 m/s wind costs it 1-3 mm at Δt ≤ 0.01 s
  and 10 mm at 0.05 s, where SE3Control (a PD law) loses 0.11 m, the cascade (whose
  integrator is slow at PX4's gains) 0.11 m, the sampled continuous law 0.30 m.
- **Hover step.** The discrete law's feed-forward sees the 1.1 m jump within one Δt and asks
  for its limit, 2 × the weight (9.8 N) within 45°, for a step or two (50.1 N with the
  cascade's limits), then settles; on the setpoint it keeps a residual of 5-11 mm RMS at
  Δt ≤ 0.1 s, where SE3Control holds 0.1 mm and the cascade 25 mm. The residual is a limit
  cycle of the law with rotorpy's attitude loop (docs/model.md, "The residual at hover"); the
  FTS law beats SE3Control on the helix, not on a setpoint. A setpoint moved while flying is
  blended by `trajectory_publisher` (`core.trajectory.Blend`), not stepped.
- **The fair rows.** Under the cascade's limits the law flies the helix exactly as under its
  own (it needs 6.9 N and less than 45° there): on the helix its limits do not favour it. Given
  the reference one Δt ahead, SE3Control gains 2-13 mm at Δt ≤ 0.02 s (56.8 mm at 0.01 s
  against the law's 7.9 mm) and the cascade 2-103 mm, the more the longer Δt (124 mm at
  0.01 s, 68.3 mm at 0.1 s): the law still beats both at every Δt ≤ 0.05 s, and at 0.1 s the
  cascade with the preview (68.3 mm) beats it (72.0 mm). On the hover step the preview
  changes nothing for either (0.1 mm, 22-25 mm).
- **ΔV_max** is far above the ~1e-26 of the LGVI plant: the certificate is proved for the
  point mass of eq. (4), and this plant has an attitude loop, motors and drag. It still
  grows with Δt, about as Δt³ for the discrete law (2e-9 m² at 2 ms, 6e-5 m² at 50 ms); the
  sampled continuous law's, in its own units (m²/s²), from 4e-4 to 0.24.

<!-- ros-case:begin -->
{ros_case}
<!-- ros-case:end -->

## Figures

Left: RMS against Δt per case (dotted: 10 mm, dashed: 30 mm; × a run that diverged).
Right: ‖b̃‖ over time on the helix; at Δt = 0.01 s the three discrete-FTS variants are the
same law with the same β, κ, so their curves coincide.

{figures}

## Runs

{table}
"""


def main(argv=None) -> int:
    """``python -m dftc_ros.sim.compare [--quick] [--out DIR] [--doc FILE] [--jobs N]``."""
    parser = argparse.ArgumentParser(
        prog='python -m dftc_ros.sim.compare',
        description="Fly the FTS laws, SE3Control and a PX4-style cascade on rotorpy's "
                    'quadrotor (offline) and write docs/comparison.md.')
    parser.add_argument('--out', type=Path, default=Path('docs/comparison'),
                        help='folder for comparison.json and the figures')
    parser.add_argument('--doc', type=Path, default=None,
                        help='the markdown to write (default: <out>/../comparison.md for the '
                             'full run, <out>/comparison.md with --quick)')
    parser.add_argument('--quick', action='store_true',
                        help='two Δt, two controllers, a 2 s helix: seconds, for the tests')
    parser.add_argument('--jobs', type=int, default=None, help='worker processes')
    parser.add_argument('--ros-case', action='store_true',
                        help='only fly the rotorpy case through the ROS nodes, compare it with '
                             'the offline run and rewrite its section of the markdown')
    args = parser.parse_args(argv)
    if args.jobs is not None and args.jobs < 1:
        parser.error('--jobs must be at least 1')
    doc = args.doc or (args.out / 'comparison.md' if args.quick
                       else args.out.parent / 'comparison.md')
    command = 'python -m dftc_ros.sim.compare ' + ' '.join(
        shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))
    if args.ros_case:
        result = ros_case(args.out, doc, command.strip())
        print(f'through ROS: max position difference from offline '
              f'{result["max_position_difference_m"]:.2g} m; wrote {doc}')
        return 0
    start = time.perf_counter()
    if args.quick:
        flights = run(QUICK['dts'], QUICK['plan'], QUICK['t_final'], args.jobs)
    else:
        flights = run(jobs=args.jobs)
    write(flights, args.out, doc, command.strip(), time.perf_counter() - start)
    for line in targets(flights):
        print(line)
    print(f'wrote {doc} and {args.out}/comparison.json')
    return 0


if __name__ == '__main__':
    sys.exit(main())
