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
Campaign: a 32-flight rotorpy campaign on 2 Dask workers against 1, and against a plain loop.

Ours: ``dftc_campaign``'s ``run_campaign`` of 32 rotorpy flights (the helix on the
hummingbird, t_final = 0.5 s, p × κ × Δt = 4 × 4 × 2) on a ``dask.distributed`` LocalCluster
of 2 worker processes, one thread each; baselines in the same run: the same campaign on a
LocalCluster of 1 worker (the speed-up), and a plain loop calling ``fly_flight`` on the same
32 flights in this process (the overhead per flight of the journal, the scheduler and the
transfers at 1 worker). Each cluster is started, and rotorpy imported on its workers, before
the clock starts (its start-up is in the details); each campaign writes to a fresh folder.
Beside the wall times, the CPU time of every process involved (this one, which holds the
scheduler and the client, and the workers) is in the details: on a loaded machine the wall
time of a flight varies several-fold, its CPU time does not, so ``cpu_overhead_percent``
(1 worker against the plain loop) is the overhead with the other load taken out.
The three runs take turns, three times, each round starting with the next one (once with
``--quick``); the figures are the medians, every round's time is in the details.

Measured on a quiet machine (docs/benchmarks.md): 1.74x at 2 workers, the wall time per flight
at 1 worker 1 % below the plain loop's (its CPU time 7.8 % above: the scheduler and the client
run in this process). On a machine shared with other test runs (load averages of 2-11) the
wall-clock medians measure the other load instead (0.89x in one such run); the CPU times vary
far less. Run it alone.

Run alone: ``python bench/campaign.py [--quick]`` prints the figures as JSON.
"""

from __future__ import annotations

import logging
import os
import tempfile
import time

from common import Figure, median, print_figures
from dftc_ros.sim.campaign import fly_flight, plan, run_campaign

NAME = 'campaign'
TITLE = 'Campaign: 32 rotorpy flights on 2 Dask workers against 1, and against a plain loop'
COMMAND = '.venv/bin/python bench/campaign.py'
SPEC = {'plant': 'rotorpy', 'params_file': 'rotorpy_helix.yaml', 't_final': 0.5,
        'grid': {'fts_controller.p': [1.1, 1.2, 1.3, 1.4],
                 'fts_controller.kappa': [0.006, 0.009, 0.012, 0.015],
                 'fts_controller.dt': [0.01, 0.02]}}


def _warm(worker_count: int):
    from distributed import Client, LocalCluster
    start = time.perf_counter()
    cluster = LocalCluster(n_workers=worker_count, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    client = Client(cluster)
    client.run(__import__, 'dftc_ros.sim.quadrotor')
    return cluster, client, time.perf_counter() - start


def _cpu(client=None) -> float:
    """CPU seconds of this process (the scheduler and the client too) and of the workers."""
    workers = client.run(time.process_time).values() if client is not None else ()
    return time.process_time() + sum(workers)


def _campaign(client, campaign) -> tuple[float, float]:
    with tempfile.TemporaryDirectory() as out:
        cpu, start = _cpu(client), time.perf_counter()
        stats = run_campaign(campaign, out, client)
        seconds, cpu = time.perf_counter() - start, _cpu(client) - cpu
    assert stats['flown'] == len(campaign.flights) and stats['failed'] == 0
    return seconds, cpu


def _plain(campaign) -> tuple[float, float]:
    cpu, start = _cpu(), time.perf_counter()
    for flight in campaign.flights:
        fly_flight(campaign.plant, flight.params)
    return time.perf_counter() - start, _cpu() - cpu


def run(quick: bool) -> list[Figure]:
    campaign = plan(SPEC)
    flights = len(campaign.flights)
    rounds = 1 if quick else 3
    times = {'plain': [], 'one': [], 'two': []}
    load = [round(x, 2) for x in os.getloadavg()]
    one, two = _warm(1), _warm(2)
    try:
        turns = {'plain': lambda: _plain(campaign), 'one': lambda: _campaign(one[1], campaign),
                 'two': lambda: _campaign(two[1], campaign)}
        for i in range(rounds):  # each round starts with the next one: drifts fall on all
            for name in list(turns)[i % 3:] + list(turns)[:i % 3]:
                times[name].append(turns[name]())
    finally:
        for cluster, client, _ in (one, two):
            client.close()
            cluster.close()
    plain, single, double = (median([w for w, _ in times[k]]) for k in ('plain', 'one', 'two'))
    cpu = {k: median([c for _, c in times[k]]) for k in times}
    details = {'flights': flights, 'rounds': rounds, 't_final_s': SPEC['t_final'],
               'cluster_start_1_s': round(one[2], 2), 'cluster_start_2_s': round(two[2], 2),
               'load_1_5_15_start': load,
               'load_1_5_15_end': [round(x, 2) for x in os.getloadavg()],
               'cpu_overhead_percent': round(100.0 * (cpu['one'] - cpu['plain'])
                                             / cpu['plain'], 2)}
    for k, label in (('plain', 'plain'), ('one', 'one_worker'), ('two', 'two_workers')):
        details[f'{label}_s'] = [round(w, 1) for w, _ in times[k]]
        details[f'{label}_cpu_s'] = [round(c, 1) for _, c in times[k]]
    overhead = 100.0 * (single - plain) / plain
    return [
        Figure('campaign_2_workers', double, single, 's', 'lower',
               f'run_campaign of {flights} rotorpy flights on 2 workers, median wall time',
               'the same campaign on 1 worker', '≥ 1.7× speed-up', COMMAND,
               details | {'speedup': round(single / double, 3)}),
        Figure('campaign_per_flight_1_worker', single / flights, plain / flights, 's/flight',
               'lower', 'run_campaign on 1 worker, wall time per flight',
               'a plain loop of fly_flight over the same flights, in one process',
               '≤ 5 % overhead', COMMAND, details | {'overhead_percent': round(overhead, 2)}),
    ]


if __name__ == '__main__':
    print_figures(run, __doc__)
