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

"""The figures of a rotorpy flight come from its forces, and its FTS gains from ``law_from``."""

from dataclasses import replace

from dftc_ros.core.laws import law_from
from dftc_ros.core.model import norm
from dftc_ros.sim.quadrotor import (
    CASES,
    fly,
    FTS_GAINS,
    FTSController,
    PerSecondGains,
    Quadrotor,
    SE3Controller,
)
import numpy as np
import pytest

CASE = replace(CASES['helix'], t_final=1.0)


def test_an_fts_flight_reports_the_peak_of_its_forces_not_of_its_errors():
    controller = FTSController('fts', FTS_GAINS)
    flight = fly(controller, CASE, 0.05)
    # the forces recorded are the law's own F_k at the states flown, computed again here
    law = law_from(controller.settings_for(0.05, Quadrotor()))
    s = flight.series
    again = [law.force(b, v, CASE.trajectory.preview(k, 0.05, law.preview_points)).force
             for k, (b, v) in enumerate(zip(s['position'], s['velocity']))]
    np.testing.assert_array_equal(s['force'], again)
    peak = float(norm(s['force']).max())
    assert peak > 1.0                            # newtons, against errors of about 1 m
    assert flight.metrics.max_thrust == peak == flight.max_thrust
    assert flight.metrics.final_position_error == flight.series['error'][-1]
    assert flight.dv_max == flight.metrics.dv_max


def test_any_controller_reports_the_peak_of_its_forces():
    flight = fly(SE3Controller(), CASE, 0.05)
    assert flight.metrics.max_thrust == flight.max_thrust == flight.series['thrust'].max()
    assert 0.5 * 9.81 < flight.max_thrust < 50.0      # N: the 0.5 kg hummingbird's range
    assert flight.dv_max is None


@pytest.mark.parametrize('gains', [FTS_GAINS, PerSecondGains(0.5, 3.0, p=1.4)])
@pytest.mark.parametrize('dt', [0.004, 0.01, 0.05])
def test_per_second_gains_are_law_froms_rates(gains, dt):
    rates = gains.base.changed({'dt': dt, 'p': gains.p, 'beta_rate': gains.beta_rate,
                                'kappa_rate': gains.kappa_rate}, running=False)
    law = law_from(gains.settings(dt))
    assert (law.gains.beta, law.gains.kappa) == (law_from(rates).gains.beta,
                                                 law_from(rates).gains.kappa)
