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
``dftc_monte_carlo``: settling-time and ΔV_max distributions over many random vehicles.

Draws N vehicles around a parameter file's values (initial state, mass, gains), runs each of
them with both laws at each Δt through ``core.simulate.simulate`` with one array entry per
vehicle (offline, core only; vehicle i is the one-vehicle run of its draw), and writes the
distributions of the settling time and of ΔV_max (eq. 35) as one figure, quantiles in JSON.

Examples
--------
    python -m dftc_ros.sim.monte_carlo --out results/monte_carlo   # 10 000 vehicles, 3 Δt
    python -m dftc_ros.sim.monte_carlo --vehicles 1000 --dt 0.02 --scheme discrete
    python -m dftc_ros.sim.monte_carlo --params-file config/enu_helix.yaml --csv --out res/e
    python -m dftc_ros.sim.monte_carlo --workers 2            # in chunks on a Dask cluster
    python -m dftc_ros.sim.monte_carlo --scheduler tcp://10.0.0.5:8786 --chunk 1000

"""

from __future__ import annotations

import argparse
import contextlib
from dataclasses import asdict, dataclass
import json
import math
from pathlib import Path
import sys
import time

from dftc_ros.core.errors import DftcError, InvalidParameterError
from dftc_ros.core.laws import law_from, SCHEME_TITLES
from dftc_ros.core.model import gain_matrix, State, VehicleModel
from dftc_ros.core.plant import Disturbance, LGVIPlant
from dftc_ros.core.settings import steps_for
from dftc_ros.core.simulate import Metrics, Run, simulate
from dftc_ros.core.trajectory import trajectory_from
from dftc_ros.sim.cases import case_params, SCHEMES
import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402, I100 - after the backend is chosen

COLOURS = {'discrete': 'tab:blue', 'continuous': 'tab:red'}
# A ΔV_max above this is a rise of 𝒱, not float noise (Table I: ~1e-38 vs 1e-6 ... 1e-2).
RISE = 1e-12
# ΔV_max above 10**OVERFLOW (a diverging vehicle's jump) share one bar at the right.
OVERFLOW = 3


@dataclass(frozen=True)
class Spread:
    """
    How far the random vehicles lie from the parameter file's values.

    Attributes
    ----------
    position : float
        b_0 = file value + U(-s, s) per axis, m.
    velocity : float
        v_0 = file value + U(-s, s) per axis, m/s.
    gain : float
        Each of β, κ, κ_t is the file value times a log-uniform factor in [1/(1+s), 1+s];
        P and P_r are D^½ P D^½ with D = diag(f_x, f_y, f_z) of three such factors (the
        diagonal entries times f_i, a full SPD matrix stays SPD).
    mass : float
        m = file value · U(1-s, 1+s), kg.
    p : tuple of 2 float
        p = U(p_lo, p_hi), within (1, 2).

    """

    position: float = 1.0
    velocity: float = 0.5
    gain: float = 1.0
    mass: float = 0.25
    p: tuple[float, float] = (1.1, 1.5)

    def __post_init__(self):
        for name in ('position', 'velocity', 'gain'):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise InvalidParameterError(f'{name} spread must be a finite number >= 0')
        if not 0.0 <= self.mass < 1.0:
            raise InvalidParameterError(f'mass spread must be in [0, 1), got {self.mass!r}')
        lo, hi = self.p
        if not 1.0 < lo <= hi < 2.0:
            raise InvalidParameterError(f'p range must satisfy 1 < lo <= hi < 2, got {self.p}')


@dataclass
class Draw:
    """
    The random inputs of one Monte Carlo run, shared by every scheme and Δt.

    ``initial`` holds the N initial states (N, 3); ``values`` the drawn settings of the
    controller by name, one per vehicle, as ``core.laws.law_from`` takes them
    (``PER_VEHICLE``): mass, p, P and P_r (N, 3, 3), and β, κ, κ_t, where the file gives
    rates ``beta_rate``, ``kappa_rate`` instead of β, κ.
    """

    initial: State
    values: dict

    @property
    def mass(self) -> np.ndarray:
        """Return the mass of each vehicle, kg."""
        return self.values['mass']

    @property
    def vehicles(self) -> int:
        """N."""
        return int(self.mass.size)


def scaled(name: str, matrix, factors: np.ndarray) -> np.ndarray:
    """
    D^½ M D^½ for each row of ``factors`` (N, 3): M_ab·√(f_a f_b), shape (N, 3, 3).

    Symmetric by construction and SPD when M is; its diagonal is M_aa·f_a exactly.
    """
    m = gain_matrix(name, matrix)
    return m * np.sqrt(factors[:, :, None] * factors[:, None, :])


def draw(params: dict, n: int, spread: Spread, rng: np.random.Generator) -> Draw:
    """N vehicles around the values of a parameter set ({node: settings})."""
    plant, control = params['lgvi_plant'], params['fts_controller']

    def factor(*shape):
        top = math.log1p(spread.gain)
        return np.exp(rng.uniform(-top, top, shape))

    position = np.asarray(plant.initial_position) + rng.uniform(
        -spread.position, spread.position, (n, 3))
    velocity = np.asarray(plant.initial_velocity) + rng.uniform(
        -spread.velocity, spread.velocity, (n, 3))
    values = {'mass': plant.mass * rng.uniform(1.0 - spread.mass, 1.0 + spread.mass, n),
              'p': rng.uniform(*spread.p, n), 'P': scaled('P', control.P, factor(n, 3)),
              'P_r': scaled('P_r', control.P_r, factor(n, 3))}
    for gain, rate in (('beta', 'beta_rate'), ('kappa', 'kappa_rate'), ('kappa_t', None)):
        name = rate if rate and getattr(control, rate) else gain
        values[name] = getattr(control, name) * factor(n)
    return Draw(State(position, velocity), values)


def group_law(control, draw_: Draw, scheme: str, dt: float):
    """Return the law of ``scheme`` at Δt = ``dt`` with the drawn per-vehicle settings."""
    return law_from(control.changed({'scheme': scheme, 'dt': dt}, running=False),
                    **draw_.values)


def quantiles(values: np.ndarray) -> dict:
    """p5, p50, p95 and max of the finite values (None if there are none)."""
    values = values[np.isfinite(values)]
    if values.size == 0:
        return {'p5': None, 'p50': None, 'p95': None, 'max': None}
    q = np.quantile(values, [0.05, 0.5, 0.95])
    return {'p5': float(q[0]), 'p50': float(q[1]), 'p95': float(q[2]),
            'max': float(values.max())}


def summarise(run: Run, seconds: float) -> dict:
    """Return the figures of one (scheme, Δt) group."""
    m = run.metrics
    n = run.diverged.size
    ok = ~run.diverged
    settled = ok & np.isfinite(run.settling_time)
    return {
        'scheme': run.scheme, 'dt': run.dt, 't_final': run.t_final, 'vehicles': n,
        'diverged': int(run.diverged.sum()),
        'settled_fraction': float(settled.sum() / n),
        'settling_tolerance': m.tolerance,
        'settling_time': quantiles(run.settling_time[settled]),
        # over every vehicle: a diverged one's ΔV_max covers the samples before it stopped
        'dV_max': quantiles(m.dv_max),
        'dV_max_zero_fraction': float((m.dv_max == 0.0).sum() / n),
        'dV_max_rise_fraction': float((m.dv_max > RISE).sum() / n),
        'final_position_error': quantiles(m.final_position_error[ok]),
        'max_thrust': quantiles(m.max_thrust[ok]),
        'seconds': seconds,
        'vehicle_steps_per_second': n * (steps_for(run.t_final, run.dt) + 1) / seconds,
    }


def run_group(params: dict, draw_: Draw, scheme: str, dt: float, t_final: float,
              tolerance: float) -> Run:
    """
    Run the vehicles of ``draw_`` with one law at one Δt (one array entry per vehicle).

    Every vehicle has the file's gravity, disturbance, trajectory and limits and its own
    drawn mass, gains and initial state; ``law_from`` makes its law, as for one vehicle.
    """
    plant, control = params['lgvi_plant'], params['fts_controller']
    disturbance = Disturbance(plant.disturbance_force, plant.disturbance_amplitude,
                              plant.disturbance_frequency)
    # the controller's model (law_from) and the plant's, each from its node
    law = group_law(control, draw_, scheme, dt)
    plant_model = VehicleModel(draw_.mass, dt, plant.gravity)
    return simulate(law, LGVIPlant(plant_model, disturbance),
                    trajectory_from(params['trajectory_publisher']), draw_.initial, t_final,
                    record=False, tolerance=tolerance)


def chunk(draw_: Draw, start: int, stop: int) -> Draw:
    """Return vehicles start ... stop-1 of a draw."""
    return Draw(State(draw_.initial.position[start:stop], draw_.initial.velocity[start:stop]),
                {name: value[start:stop] for name, value in draw_.values.items()})


def joined(runs: list) -> Run:
    """
    One run of the vehicles of ``runs`` in order, as if run together.

    Vehicle i of a batch is its one-vehicle run by construction, so the metrics of chunks
    laid end to end are those of the whole batch; ``reason`` is that of the first chunk
    where a vehicle diverged, which numbers its vehicles from the chunk's first.
    """
    first = runs[0]
    metrics = Metrics((sum(r.diverged.size for r in runs),), first.metrics.tolerance)
    for name in ('dv_max', 'samples', 'final_position_error', 'max_thrust', 'settling_time',
                 'last_t'):
        setattr(metrics, name, np.concatenate([getattr(r.metrics, name) for r in runs]))
    reason, start = '', 0
    for run in runs:
        if run.reason and not reason:
            reason = f'vehicles from {start}: {run.reason}'
        start += run.diverged.size
    return Run(first.scheme, first.dt, first.t_final, metrics,
               np.concatenate([r.settling_time for r in runs]),
               np.concatenate([r.diverged for r in runs]), reason)


def run_all(params: dict, draw_: Draw, schemes, dts, t_final: float,
            tolerance: float, client=None, chunk_size: int = 2500) -> dict:
    """
    Run every (scheme, Δt) group; return {(scheme, dt): (Run, summary)}.

    With a ``distributed.Client``, each group's vehicles go to its workers in chunks of
    ``chunk_size``, and are joined back in order: the same numbers as in one process.
    """
    results = {}
    for scheme in schemes:
        for dt in dts:
            start = time.perf_counter()
            if client is None:
                run = run_group(params, draw_, scheme, dt, t_final, tolerance)
            else:
                cuts = range(0, draw_.vehicles, chunk_size)
                futures = [client.submit(run_group, params,
                                         chunk(draw_, a, min(a + chunk_size, draw_.vehicles)),
                                         scheme, dt, t_final, tolerance, pure=False)
                           for a in cuts]
                run = joined(client.gather(futures))
            results[(scheme, dt)] = (run, summarise(run, time.perf_counter() - start))
    return results


def percent(fraction: float) -> str:
    """Show a share as a percentage with the digits that make a small one visible: 0.3 %, 12 %."""
    if fraction == 0.0 or fraction >= 0.1:
        return f'{fraction:.0%}'
    return f'{fraction:.1%}' if fraction >= 0.001 else f'{fraction:.2%}'


def plot(results: dict, dts, t_final: float, tolerance: float, n: int, path) -> None:
    """
    Settling-time histograms (top row) and ΔV_max histograms (bottom row), one column per Δt.

    Bars are in percent of the vehicles of a group; vehicles that never settle (or diverge)
    are counted in the legends. ΔV_max = 0 (𝒱 never rises at all) has its own bar at the
    left, ΔV_max > 1e3 (a diverged vehicle's jump before it stopped) one at the right.
    """
    schemes = sorted({scheme for scheme, _ in results}, key=SCHEMES.index)
    fig, axes = plt.subplots(2, len(dts), figsize=(4.6 * len(dts) + 0.6, 8.4), squeeze=False)
    positive = np.concatenate([r.metrics.dv_max[r.metrics.dv_max > 0.0]
                               for r, _ in results.values()]
                              + [np.array([1e-30, 1.0])])
    lo = math.floor(math.log10(positive.min())) - 1
    hi = min(math.ceil(math.log10(positive.max())) + 1, OVERFLOW)
    edges = np.arange(lo, hi + 0.5, 1.0)
    zero_at, over_at = lo - 1.5, hi + 1.5
    for column, dt in enumerate(dts):
        top, bottom = axes[0, column], axes[1, column]
        latest = max([float(np.nanmax(r.settling_time, initial=0.0))
                      for (_, d), (r, _) in results.items() if d == dt] + [0.0])
        span = min(t_final, max(latest * 1.1, 10 * dt))
        for scheme in schemes:
            run, summary = results[(scheme, dt)]
            ok = ~run.diverged
            colour = COLOURS[scheme]
            weight = 100.0 / summary['vehicles']
            settled = run.settling_time[ok & np.isfinite(run.settling_time)]
            label = f'{SCHEME_TITLES[scheme]}: {percent(summary["settled_fraction"])} settle'
            if settled.size:
                label += f', median {np.median(settled):.2f} s'
            if summary['diverged']:
                label += (f'\n    {summary["diverged"]} diverged '
                          f'({percent(summary["diverged"] / summary["vehicles"])})')
            top.hist(settled, bins=np.linspace(0.0, span, 41), histtype='stepfilled',
                     alpha=0.35, color=colour, edgecolor=colour, linewidth=1.2,
                     weights=np.full(settled.size, weight), label=label)
            dv = run.metrics.dv_max
            logs = np.log10(dv[dv > 0.0])
            over = int((logs > hi).sum())
            logs = logs[logs <= hi]
            bottom.hist(logs, bins=edges, histtype='stepfilled', alpha=0.35, color=colour,
                        edgecolor=colour, linewidth=1.2, weights=np.full(logs.size, weight),
                        label=f'{SCHEME_TITLES[scheme]}: '
                              f'{percent(summary["dV_max_rise_fraction"])} rise > {RISE:g}')
            zeros = int((dv == 0.0).sum())
            for at, count in ((zero_at, zeros), (over_at, over)):
                if count:
                    bottom.bar(at, count * weight, width=0.8, color=colour, alpha=0.35,
                               edgecolor=colour)
        top.set_title(f'Δt = {dt:g} s')
        top.set_xlabel(f'settling time to ‖b̃‖ ≤ {tolerance:g} m (s)')
        top.set_xlim(0.0, span)
        bottom.axvspan(zero_at - 0.5, math.log10(RISE), color='grey', alpha=0.1, lw=0)
        bottom.text((lo + math.log10(RISE)) / 2, 0.55, f'float noise\n(< {RISE:g})',
                    transform=bottom.get_xaxis_transform(), ha='center', va='center',
                    fontsize=8, color='dimgrey')
        step = 5 if hi - lo > 20 else 2
        ticks = [x for x in range(lo, hi + 1) if x % step == 0]
        bottom.set_xticks([zero_at] + ticks + [over_at],
                          ['0'] + [f'1e{x}' for x in ticks] + [f'>1e{hi}'])
        bottom.set_xlim(zero_at - 0.8, over_at + 0.8)
        bottom.set_xlabel(r'$\Delta\mathcal{V}_{max}$ of eq. (35)  (log scale; 0 = never rises)')
        for axis in (top, bottom):
            axis.grid(True, alpha=0.3)
            axis.legend(loc='upper left', fontsize=8, framealpha=0.92)
            axis.set_ylim(0.0, axis.get_ylim()[1] * 1.45)
        if column == 0:
            top.set_ylabel('vehicles (%)')
            bottom.set_ylabel('vehicles (%)')
    fig.suptitle(f'Monte Carlo over {n:,} random vehicles per law and Δt (initial state, mass, '
                 f'gains drawn around the parameter file; t_f = {t_final:g} s)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_csv(results: dict, draw_: Draw, control, path) -> None:
    """
    One row per vehicle and group: inputs and metrics.

    P1, P2, P3 are the diagonal of the vehicle's P (discrete) or P_r (continuous); β, κ
    and κ_t are those its law flew with (from the rates, if the file gives them).
    """
    columns = ['scheme', 'dt', 'vehicle', 'x0', 'y0', 'z0', 'vx0', 'vy0', 'vz0', 'mass', 'p',
               'P1', 'P2', 'P3', 'beta_or_kappa_t', 'kappa', 'dV_max', 'settling_time',
               'final_position_error', 'max_thrust', 'diverged']
    n = draw_.vehicles
    with open(path, 'w') as out:
        out.write(','.join(columns) + '\n')
        for (scheme, dt), (run, _) in results.items():
            g = group_law(control, draw_, scheme, dt).gains
            discrete = scheme == 'discrete'
            m = run.metrics
            table = np.column_stack([
                np.arange(n), draw_.initial.position, draw_.initial.velocity,
                draw_.mass, g.p, np.diagonal(g.P if discrete else g.P_r, axis1=1, axis2=2),
                g.beta if discrete else g.kappa_t, g.kappa if discrete else np.full(n, np.nan),
                m.dv_max, run.settling_time, m.final_position_error, m.max_thrust,
                run.diverged])
            for row in table:
                out.write(f'{scheme},{dt:g},' + ','.join(f'{x:.17g}' for x in row) + '\n')


def parser() -> argparse.ArgumentParser:
    """Build the command line of dftc_monte_carlo."""
    ap = argparse.ArgumentParser(
        prog='dftc_monte_carlo', description=__doc__.lstrip().split('\n\n')[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='\n'.join(__doc__.lstrip().split('\n')[6:]))
    ap.add_argument('--params-file', metavar='YAML', default='paper_dt0p01.yaml',
                    help='the values the vehicles are drawn around (default: the bundled '
                         'paper_dt0p01.yaml)')
    ap.add_argument('--vehicles', type=int, default=10000, metavar='N',
                    help='vehicles per law and Δt (default 10000)')
    ap.add_argument('--dt', type=float, nargs='+', default=[0.01, 0.05, 0.1], metavar='S',
                    help='sampling periods, s (default 0.01 0.05 0.1)')
    ap.add_argument('--t-final', type=float, default=30.0, metavar='S',
                    help='length of every run, s (default 30)')
    ap.add_argument('--scheme', choices=SCHEMES, nargs='+', default=list(SCHEMES),
                    help='laws to run (default both)')
    ap.add_argument('--settling-tolerance', type=float, default=1e-2, metavar='M',
                    help='‖b̃‖ bound of the settling time, m (default 0.01)')
    ap.add_argument('--position-spread', type=float, default=Spread.position, metavar='M',
                    help='b_0 = file value + U(-M, M) per axis, m (default 1)')
    ap.add_argument('--velocity-spread', type=float, default=Spread.velocity, metavar='M/S',
                    help='v_0 = file value + U(-M/S, M/S) per axis, m/s (default 0.5)')
    ap.add_argument('--gain-spread', type=float, default=Spread.gain, metavar='S',
                    help='gains times a log-uniform factor in [1/(1+S), 1+S] (default 1)')
    ap.add_argument('--mass-spread', type=float, default=Spread.mass, metavar='S',
                    help='m = file value · U(1-S, 1+S) (default 0.25)')
    ap.add_argument('--p-range', type=float, nargs=2, default=Spread.p, metavar=('LO', 'HI'),
                    help='p = U(LO, HI), 1 < LO <= HI < 2 (default 1.1 1.5)')
    ap.add_argument('--seed', type=int, default=0, help='of the random draw (default 0)')
    ap.add_argument('--csv', action='store_true', help='also write vehicles.csv')
    ap.add_argument('--out', default='results/monte_carlo', metavar='DIR',
                    help='output folder (default results/monte_carlo)')
    ap.add_argument('--quiet', action='store_true', help='print nothing but errors')
    where = ap.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, metavar='N',
                       help='run the vehicles in chunks on a local Dask cluster of N worker '
                            'processes')
    where.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                       help='run the vehicles in chunks on the cluster of this dask scheduler')
    ap.add_argument('--chunk', type=int, default=2500, metavar='N',
                    help='vehicles per task on a cluster (default 2500)')
    return ap


def main(argv=None) -> int:
    """Entry point of ``dftc_monte_carlo``; returns the exit code."""
    args = parser().parse_args(argv)
    out = Path(args.out)
    try:
        if args.vehicles < 1:
            raise InvalidParameterError(f'--vehicles must be >= 1, got {args.vehicles}')
        if not args.t_final > 0.0:
            raise InvalidParameterError(f'--t-final must be > 0 s, got {args.t_final}')
        if not all(math.isfinite(dt) and dt > 0.0 for dt in args.dt):
            raise InvalidParameterError(f'--dt must be > 0 s, got {args.dt}')
        params = case_params(args.params_file)
        spread = Spread(args.position_spread, args.velocity_spread, args.gain_spread,
                        args.mass_spread, tuple(args.p_range))
        if args.chunk < 1:
            raise InvalidParameterError(f'--chunk must be >= 1, got {args.chunk}')
        if args.workers is not None and args.workers < 1:
            raise InvalidParameterError(f'--workers must be >= 1, got {args.workers}')
        vehicles = draw(params, args.vehicles, spread, np.random.default_rng(args.seed))
        dts = sorted(set(args.dt))
        with contextlib.ExitStack() as stack:
            client = None
            if args.workers or args.scheduler:
                from dftc_ros.sim.campaign import connect
                client = stack.enter_context(connect(args.workers, args.scheduler))
            results = run_all(params, vehicles, args.scheme, dts, args.t_final,
                              args.settling_tolerance, client, args.chunk)
    except DftcError as error:
        print(f'dftc_monte_carlo: error: {error}', file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    summary = {'params_file': str(args.params_file), 'vehicles': args.vehicles,
               'seed': args.seed, 't_final': args.t_final, 'spread': asdict(spread),
               'groups': [s for _, s in results.values()]}
    (out / 'monte_carlo.json').write_text(json.dumps(summary, indent=2) + '\n')
    plot(results, dts, args.t_final, args.settling_tolerance, args.vehicles,
         out / 'monte_carlo.png')
    if args.csv:
        write_csv(results, vehicles, params['fts_controller'], out / 'vehicles.csv')
    if not args.quiet:
        for s in summary['groups']:
            st = s['settling_time']['p50']
            print(f'{s["scheme"]:>10} Δt={s["dt"]:<5g} settled {s["settled_fraction"]:6.1%}'
                  f' (median {st if st is None else round(st, 3)} s), ΔV_max p50 '
                  f'{s["dV_max"]["p50"]:.3g}, rise > {RISE:g}: {s["dV_max_rise_fraction"]:.1%},'
                  f' diverged {s["diverged"]}, {s["vehicle_steps_per_second"] / 1e6:.1f} M '
                  'vehicle-steps/s')
        print(f'wrote {out / "monte_carlo.png"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
