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
The three runs take turns, twice (once with ``--quick``); the figures are the medians.

Limits: the machine has 2 cores shared with other engineers' tests, so the 2-worker run
competes with whatever else runs; the load average is in docs/benchmarks.md's Machine section.

Run alone: ``python bench/campaign.py [--quick]`` prints the figures as JSON.
"""

from __future__ import annotations

import logging
import tempfile
import time

from common import Figure, median, print_figures
from dftc_ros.sim.campaign import fly_flight, plan, run_campaign

NAME = 'campaign'
TITLE = 'Campaign: 32 rotorpy flights on 2 Dask workers against 1, and against a plain loop'
COMMAND = 'bash .ci/dev bench --only campaign'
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


def _campaign(client, campaign) -> float:
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        stats = run_campaign(campaign, out, client)
        seconds = time.perf_counter() - start
    assert stats['flown'] == len(campaign.flights) and stats['failed'] == 0
    return seconds


def _plain(campaign) -> float:
    start = time.perf_counter()
    for flight in campaign.flights:
        fly_flight(campaign.plant, flight.params)
    return time.perf_counter() - start


def run(quick: bool) -> list[Figure]:
    campaign = plan(SPEC)
    flights = len(campaign.flights)
    rounds = 1 if quick else 2
    times = {'plain': [], 'one': [], 'two': []}
    one, two = _warm(1), _warm(2)
    try:
        for _ in range(rounds):
            times['plain'].append(_plain(campaign))
            times['one'].append(_campaign(one[1], campaign))
            times['two'].append(_campaign(two[1], campaign))
    finally:
        for cluster, client, _ in (one, two):
            client.close()
            cluster.close()
    plain, single, double = (median(times[k]) for k in ('plain', 'one', 'two'))
    details = {'flights': flights, 'rounds': rounds, 't_final_s': SPEC['t_final'],
               'plain_s': [round(t, 2) for t in times['plain']],
               'one_worker_s': [round(t, 2) for t in times['one']],
               'two_workers_s': [round(t, 2) for t in times['two']],
               'cluster_start_1_s': round(one[2], 2), 'cluster_start_2_s': round(two[2], 2)}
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
