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
The FTS law on rotorpy's helix through late odometry, in-process: rolled forward or not.

Each flight is ``core.flight.fly_stream``: the controller loop of ``fts_controller`` (its
screening, failsafe and status included) against rotorpy's hummingbird
(``sim.quadrotor.QuadrotorPlant``), config/rotorpy_helix.yaml as shipped (Δt = 0.01 s, 2 ms
integration steps, the default limits), 10 s from 0.6 m off the helix's start. The odometry of
each t_k reaches the loop a constant D late. Timer sampling (the config's) rolls it forward over
the commands sent since its stamp; odometry sampling answers it at its stamp when it comes,
used as if current. Prints, per D, the RMS of ‖b̃‖ over the second 5 s (m) of both, and the
variants of the 200 ms row that docs/model.md names. About 3 minutes on one core.

    python bench/latency_rotorpy.py            # prints the table as JSON
"""

from __future__ import annotations

import json
import sys

LATENCIES = (0.0, 0.02, 0.05, 0.1, 0.2)
#: The 200 ms row again with: no output limits, p = 1.12.
VARIANTS = {'no limits': {'thrust_to_weight': 100.0, 'max_tilt': 89.0}, 'p 1.12': {'p': 1.12}}


def flight(latency: float, sampling: str = 'timer', changes: dict | None = None) -> dict:
    from dftc_ros.core.flight import fly_stream, Stream
    from dftc_ros.sim.cases import case_params
    from dftc_ros.sim.quadrotor import Quadrotor, QuadrotorPlant
    params = case_params('rotorpy_helix.yaml')
    plant = params['rotorpy_plant']
    controller = params['fts_controller'].changed({'sampling': sampling, **(changes or {})},
                                                  running=False)
    quad = Quadrotor(plant.vehicle, plant.step, None, plant.t_final, plant.initial_position,
                     plant.initial_velocity)
    flown = fly_stream(controller, QuadrotorPlant(quad), params['trajectory_publisher'],
                       Stream(latency=latency), plant.t_final)
    return {'latency_s': latency, 'sampling': sampling, 'changes': changes or {},
            'rms_error_m': None if flown.diverged else flown.rms_error(after=plant.t_final / 2),
            'diverged': flown.diverged, 'reason': flown.reason}


def main() -> int:
    rows = [flight(d, s) for s in ('timer', 'odometry') for d in LATENCIES]
    rows += [flight(0.2, 'timer', changes) for changes in VARIANTS.values()]
    print(json.dumps(rows, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
