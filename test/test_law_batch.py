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

"""``law_from`` for a batch: a Monte Carlo vehicle flies the law of its own settings."""

from dftc_ros.config import with_overrides
from dftc_ros.core.errors import InvalidParameterError
from dftc_ros.core.laws import law_from
from dftc_ros.core.model import State, VehicleModel
from dftc_ros.core.plant import LGVIPlant
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.core.simulate import simulate
from dftc_ros.core.trajectory import Helix
from dftc_ros.sim import monte_carlo
from dftc_ros.sim.cases import case_params
import numpy as np
import pytest


@pytest.mark.parametrize('scheme', ['discrete', 'continuous'])
def test_a_monte_carlo_vehicle_flies_the_law_of_its_own_settings(scheme):
    # gains per second and a thrust limit from each vehicle's own weight: vehicle i of the
    # batch is the one-vehicle run of law_from(the file's settings with its drawn values)
    params = with_overrides(case_params('paper_dt0p05.yaml'),
                            {'beta_rate': 1.0, 'kappa_rate': 4.18, 'thrust_to_weight': 1.05})
    draw = monte_carlo.draw(params, 6, monte_carlo.Spread(), np.random.default_rng(3))
    assert {'beta_rate', 'kappa_rate'} <= set(draw.values)
    batch, _ = monte_carlo.run_all(params, draw, [scheme], [0.02], 1.5, 1e-2)[(scheme, 0.02)]
    control, plant = params['fts_controller'], params['lgvi_plant']
    saturated = 0
    for i in range(6):
        own = {name: value[i].ravel().tolist() if value.ndim > 1 else float(value[i])
               for name, value in draw.values.items()}
        settings = control.changed({'scheme': scheme, 'dt': 0.02, **own}, running=False)
        law = law_from(settings)
        run = simulate(law, LGVIPlant(VehicleModel(own['mass'], 0.02, plant.gravity)), Helix(),
                       State(draw.initial.position[i], draw.initial.velocity[i]), 1.5,
                       tolerance=1e-2)
        assert batch.summary(i) == run.summary()
        saturated += run.metrics.max_thrust >= law.limits.max_thrust * (1 - 1e-12)
    assert saturated > 0          # the per-vehicle thrust limit was reached, and held


def test_law_from_gives_each_vehicle_its_rates():
    settings = ControllerSettings(dt=0.01, beta_rate=1.0, kappa_rate=4.0)
    p = np.array([1.1, 1.2, 1.5])
    law = law_from(settings, p=p, beta_rate=np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(law.gains.beta, [0.01, 0.02, 0.03])
    for i in range(3):
        one = law_from(settings.changed({'p': float(p[i])}, running=False)).gains.kappa
        assert law.gains.kappa[i] == one


def test_law_from_refuses_what_it_cannot_take_per_vehicle():
    with pytest.raises(InvalidParameterError, match='one per vehicle only .*; got dt'):
        law_from(ControllerSettings(), dt=np.array([0.01, 0.02]))
    with pytest.raises(InvalidParameterError, match='of vehicle 1'):
        law_from(ControllerSettings(), P=np.array([[1.0, 1.0, 1.0], [1.0, -1.0, 1.0]]))
