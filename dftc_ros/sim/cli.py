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
``dftc_sim``: run a scenario, Table I or a Δt sweep, offline or through the ROS 2 nodes.

Examples
--------
    dftc_sim --table1 --out results/table1            # six paper cases over ROS 2 topics
    dftc_sim --offline --table1 --out results/offline # the same with the core only
    dftc_sim --params-file config/paper_dt0p05.yaml --scheme continuous --out results/c05
    dftc_sim --offline --sweep --out results/sweep    # ΔV_max against Δt, 24 step sizes
    dftc_sim --recover results/c05/bag                # complete the bag of a killed run
    dftc_sim --plant rotorpy --out results/rotorpy     # the helix on rotorpy's quadrotor

A ROS run is isolated: it picks a free ROS_DOMAIN_ID of its own (printed) unless given
--domain, and fails (exit 1) if another node publishes on a topic of its loop.

"""

from __future__ import annotations

import argparse
import errno
import faulthandler
import json
import math
from pathlib import Path
import re
import sys

from dftc_ros.config import load_params, scenario_of, with_overrides
from dftc_ros.core.errors import DftcError
from dftc_ros.core.laws import SCHEME_TITLES
from dftc_ros.core.simulate import Run, run_scenario
from dftc_ros.sim import plots, RunFailedError, UsageError
from dftc_ros.sim.cases import PAPER_CASES, resolve_params_file, SCHEMES, SWEEP_STEPS
from dftc_ros.sim.extras import MissingExtraError
from dftc_ros.sim.outputs import clear_outputs, RUN_OUTPUTS, write_run, write_table1

#: A ROS namespace: '/' or '/name[/name...]' of letters, digits and underscores.
NAMESPACE = re.compile(r'/|(/[A-Za-z_][A-Za-z0-9_]*)+')
#: The files of --table1 and --sweep at the top of --out.
TABLE1_OUTPUTS = ('table1.md', 'table1.json')
SWEEP_OUTPUTS = ('sweep.json', 'dv_max_vs_dt.png')


def scenario_params(args, params_file, dt=None, t_final=None, scheme=None) -> dict:
    """{node: settings} of one scenario: the YAML, as --namespace reads it, then the CLI's."""
    params = load_params(resolve_params_file(params_file), namespace=args.namespace or '/')
    return with_overrides(params, {'dt': dt if dt is not None else args.dt, 'scheme':
                                   scheme or args.scheme, 't_final': t_final if t_final
                                   is not None else args.t_final})


def run_case(args, params: dict, out: Path, label: str = '') -> tuple[dict, Run]:
    """
    Run one scenario in the chosen mode; write run.csv, summary.json and the plot.

    Returns the summary (as written to summary.json) and the :class:`Run`.

    Raises
    ------
    UsageError
        If ``t_final`` is 0 (a node's "run until stopped"; a dftc_sim run needs an end).
    InvalidParameterError
        If the three nodes' settings do not fit together (:class:`Scenario`).
    RunFailedError
        If the ROS run did not complete.

    """
    rotorpy = args.plant == 'rotorpy'
    if rotorpy:
        from dftc_ros.sim.quadrotor import rotorpy_scenario
        plant = rotorpy_scenario(params)[0]  # checked: dt, the vehicle's mass, sampling
    else:
        scenario = scenario_of(params)  # checked: one dt, at least one step, a start
        plant = scenario.plant
    if not plant.t_final > 0.0:
        raise UsageError('a dftc_sim run needs t_final > 0 s (0 runs the nodes until '
                         'stopped); set it in the file or with --t-final')
    mode = 'offline' if args.offline else 'ros'
    clear_outputs(out, RUN_OUTPUTS)  # a run that fails leaves no older results beside its own
    if args.offline and rotorpy:
        from dftc_ros.sim.quadrotor import rotorpy_run
        run = rotorpy_run(params)[0]
    elif args.offline:
        run = run_scenario(scenario)
    else:
        from dftc_ros.sim.orchestrate import ros_run  # rclpy only on this path
        run = ros_run(params, out, label=label, timeout=args.timeout, quiet=args.quiet,
                      namespace=args.namespace, domain=args.domain,
                      plant='rotorpy_plant' if rotorpy else 'lgvi_plant')
    summary = write_run(run, out, mode)
    if not args.no_plots:
        on = f", rotorpy's {params['rotorpy_plant'].vehicle}" if rotorpy else ''
        plots.plot_run(run, f'{SCHEME_TITLES[run.scheme]}{on}, Δt = {run.dt:g} s, '
                       f't_f = {run.t_final:g} s ({mode})', out / 'errors_thrust.png')
    return summary, run


def table1(args, out: Path) -> list[dict]:
    """Make the six runs of Table I and Figs. 1-4."""
    rows = []
    figures = plots.figure_paths(out)
    clear_outputs(out, TABLE1_OUTPUTS + tuple(str(path.relative_to(out))
                                              for path in figures.values()))
    for index, (name, dt, t_final) in enumerate(PAPER_CASES):
        for scheme in SCHEMES:
            case = out / f'{scheme}_dt{dt:g}_tf{t_final:g}'
            params = scenario_params(args, name, scheme=scheme)
            label = f'[{len(rows) + 1}/{len(PAPER_CASES) * len(SCHEMES)}] {scheme} Δt={dt:g}'
            summary, run = run_case(args, params, case, label)
            rows.append(summary)
            _say(args, f'{label}: ΔV_max = {_e(summary["dV_max"])}, final ‖b̃‖ = '
                 f'{_e(summary["final_position_error"])} m, max ‖F‖ = '
                 f'{_e(summary["max_thrust"], ".2f")} N')
            if (scheme, dt) in figures and not args.no_plots:
                mode = 'offline' if args.offline else 'over ROS 2 topics'
                fig = index * len(SCHEMES) + SCHEMES.index(scheme) + 1
                plots.plot_run(run, f'Fig. {fig}: {SCHEME_TITLES[scheme]}, Δt = {dt:g} s, '
                               f't_f = {t_final:g} s ({mode})', figures[(scheme, dt)])
    write_table1(rows, out)
    return rows


def sweep(args, out: Path) -> dict:
    """ΔV_max against Δt for both schemes (offline core), 24 step sizes 0.005 ... 0.2 s."""
    result = {}
    t_final = args.t_final or 10.0
    clear_outputs(out, SWEEP_OUTPUTS)
    for scheme in SCHEMES:
        rows = []
        for dt in SWEEP_STEPS:
            params = scenario_params(args, args.params_file or PAPER_CASES[0][0], dt=dt,
                                     t_final=t_final, scheme=scheme)
            rows.append(run_scenario(scenario_of(params), record=False).summary())
        result[scheme] = rows
    out.mkdir(parents=True, exist_ok=True)
    (out / 'sweep.json').write_text(json.dumps(result, indent=2) + '\n')
    plots.plot_sweep(result, out / 'dv_max_vs_dt.png')
    return result


def recover(args, bag: Path) -> int:
    """``--recover BAG``: rewrite the bag of a killed run as a complete one (exit 0)."""
    from dftc_ros.sim.recorder import recover_bag  # rosbags, no rclpy
    if not bag.is_dir():
        raise UsageError(f'--recover: {str(bag)!r} is not a bag folder')
    counts = recover_bag(bag)
    _say(args, f'{bag}: {sum(counts.values())} messages on {len(counts)} topics: '
         + ', '.join(f'{topic} {n}' for topic, n in counts.items()))
    return 0


def _e(value, spec='.4e') -> str:
    return 'n/a' if value is None else format(value, spec)


def _say(args, text):
    if not args.quiet:
        print(text, flush=True)


def parser() -> argparse.ArgumentParser:
    """Build the command line of dftc_sim."""
    ap = argparse.ArgumentParser(
        prog='dftc_sim', description=__doc__.lstrip().split('\n\n')[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='\n'.join(__doc__.lstrip().split('\n')[2:]))
    what = ap.add_mutually_exclusive_group()
    what.add_argument('--table1', action='store_true',
                      help='run the six cases of Table I and write table1.md/json and Figs. 1-4')
    what.add_argument('--sweep', action='store_true',
                      help='ΔV_max against Δt for both schemes (offline core), 24 step sizes')
    ap.add_argument('--offline', action='store_true',
                    help='use the core only, no ROS processes')
    ap.add_argument('--params-file', metavar='YAML',
                    help='ROS 2 parameters file (default: the bundled paper_dt0p01.yaml; '
                         'rotorpy_helix.yaml with --plant rotorpy)')
    ap.add_argument('--plant', choices=('lgvi', 'rotorpy'), default='lgvi',
                    help="the vehicle: lgvi (the paper's point mass, default) or rotorpy "
                         "(rotorpy's quadrotor, rotorpy_plant in lockstep)")
    ap.add_argument('--scheme', choices=SCHEMES, help='override fts_controller.scheme')
    ap.add_argument('--dt', type=float, help='override dt (s) of all three nodes')
    ap.add_argument('--t-final', type=float, help="override the plant's t_final (s)")
    ap.add_argument('--out', default='results', metavar='DIR', help='output folder')
    ap.add_argument('--timeout', type=float, default=120.0,
                    help='wall-clock limit of one ROS run, s (default 120)')
    ap.add_argument('--domain', type=int, metavar='N',
                    help='ROS_DOMAIN_ID of the ROS runs (default: a free one of 10-99, '
                         'whatever ROS_DOMAIN_ID says)')
    ap.add_argument('--namespace', default='', metavar='NS',
                    help='run the nodes and their topics under NS, e.g. /uav1 (default: /)')
    what.add_argument('--recover', metavar='BAG',
                      help='complete the bag of a run that was killed (rewrites it with '
                           'every message that reached its file) and exit')
    ap.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    ap.add_argument('--quiet', action='store_true', help='print only errors')
    return ap


def main(argv=None) -> int:
    """Entry point of ``dftc_sim``; returns the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ['--compare']:     # the quadrotor comparison: its own options
        try:
            from dftc_ros.sim.compare import main as compare
        except MissingExtraError as error:     # rotorpy
            print(f'dftc_sim: error: {error}', file=sys.stderr)
            return 2
        return compare(argv[1:])
    try:  # a crash in a C extension still leaves a Python stack on stderr
        faulthandler.enable()
    except (AttributeError, OSError, ValueError):
        pass  # stderr is not a real file (captured): nothing to enable it on
    args = parser().parse_args(argv)
    out = Path(args.out)
    try:
        if not (math.isfinite(args.timeout) and args.timeout > 0.0):
            raise UsageError(f'--timeout must be a finite number of seconds > 0, got '
                             f'{args.timeout:g}')
        if args.domain is not None and not 0 <= args.domain <= 232:
            raise UsageError(f'--domain must be a ROS_DOMAIN_ID of 0-232, got {args.domain}')
        if args.namespace and not NAMESPACE.fullmatch(args.namespace):
            raise UsageError(f'--namespace must be / or /name[/name...] of letters, digits and '
                             f'_, got {args.namespace!r}')
        if args.recover:
            return recover(args, Path(args.recover))
        if args.table1:
            if args.params_file or args.dt or args.t_final or args.plant != 'lgvi':
                raise UsageError('--table1 runs the bundled paper cases; it takes no '
                                 '--params-file, --dt, --t-final or --plant')
            table1(args, out)
            _say(args, f'wrote {out / "table1.md"}')
            if args.offline and not args.no_plots:
                sweep(args, out)
                _say(args, f'wrote {out / "dv_max_vs_dt.png"}')
        elif args.sweep:
            if args.plant != 'lgvi':
                raise UsageError("--sweep is the paper's point mass (the LGVI plant); for "
                                 'rotorpy, python -m dftc_ros.sim.compare sweeps Δt')
            sweep(args, out)
            _say(args, f'wrote {out / "dv_max_vs_dt.png"}')
        else:
            default = 'rotorpy_helix.yaml' if args.plant == 'rotorpy' else PAPER_CASES[0][0]
            summary, _ = run_case(args, scenario_params(args, args.params_file or default),
                                  out)
            _say(args, json.dumps(summary, indent=2))
            if summary.get('diverged'):
                return 1
    except RunFailedError as error:
        print(f'dftc_sim: error: {error}', file=sys.stderr)
        return 1
    except DftcError as error:
        print(f'dftc_sim: error: {error}', file=sys.stderr)
        return 2
    except OSError as error:  # e.g. --out names a file, or a folder we may not write
        print(f'dftc_sim: error: {error.strerror}: {error.filename or out}', file=sys.stderr)
        # a full disk is no mistake in the arguments: the run failed
        return 1 if error.errno in (errno.ENOSPC, errno.EDQUOT) else 2
    except KeyboardInterrupt:
        print('dftc_sim: interrupted', file=sys.stderr)
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())
