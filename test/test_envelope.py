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

"""The envelope the law has flown (docs/envelope.md) and the controller's WARN outside it."""

import itertools
from pathlib import Path

from dftc_ros.core import envelope
from dftc_ros.core.controller import ControllerLoop
from dftc_ros.core.laws import law_from
from dftc_ros.core.monitor import WARN
from dftc_ros.core.settings import ControllerSettings
from dftc_ros.sim import envelope as study
import pytest
import yaml

DOCS = Path(__file__).resolve().parents[1] / 'docs'


def test_the_shipped_envelope_is_the_campaign_in_the_docs():
    spec = yaml.safe_load((DOCS / 'envelope.yaml').read_text())
    rows = study.read(DOCS / 'envelope' / 'results.csv')
    grid = spec['grid']
    expected = {(case, p, dt, vehicle) for case, p, dt, vehicle in itertools.product(
        spec['cases'], grid['fts_controller.p'], grid['fts_controller.dt'],
        grid['rotorpy_plant.vehicle'])}
    flown = {(r['case'], float(r['fts_controller.p']), float(r['fts_controller.dt']),
              r['rotorpy_plant.vehicle']) for r in rows if r['failed'] == 'False'}
    assert flown == expected                  # every flight of the spec, none failed
    assert envelope.FLOWN == study.worst(rows)
    params = yaml.safe_load((DOCS.parent / 'config' / spec['params_file']).read_text())
    gains = params['/**/fts_controller']['ros__parameters']
    assert (gains['beta_rate'], gains['kappa_rate']) == envelope.RATES   # the gains it flew
    doc = (DOCS / 'envelope.md').read_text()
    assert study.table(envelope.FLOWN) in doc
    # the corners and gusts of the smaller campaign: every flight there, its tables in the doc
    more = yaml.safe_load((DOCS / 'envelope_corners_gusts.yaml').read_text())
    rows = study.read(DOCS / 'envelope' / 'corners_gusts.csv')
    assert len([r for r in rows if r['failed'] == 'False']) == len(more['cases']) * len(
        list(itertools.product(*more['grid'].values())))
    assert study.case_tables(rows) in doc


def test_the_defaults_lie_inside_and_a_steep_p_outside_with_the_flight_named():
    assert envelope.outside(ControllerSettings()) is None
    reason = envelope.outside(ControllerSettings(p=1.5))
    error, vehicle, case = envelope.FLOWN[(1.5, 0.01)]
    assert error > envelope.LIMIT
    assert reason.startswith('p = 1.5 at dt = 0.01 s lies outside the envelope')
    assert f'the {vehicle} strayed {error * 1e3:.0f} mm from the {case} reference' in reason
    # between flown settings, the nearest one judges (Δt on a log scale)
    assert envelope.outside(ControllerSettings(p=1.45, dt=0.009)) == reason.replace(
        'p = 1.5 at dt = 0.01 s', 'p = 1.45 at dt = 0.009 s')


@pytest.mark.parametrize('changes', [
    {'scheme': 'continuous', 'p': 1.5},
    {'beta': 0.01, 'kappa': 0.009, 'beta_rate': 0.0, 'kappa_rate': 0.0, 'p': 1.5},  # paper
])
def test_what_the_campaign_did_not_fly_is_not_judged(changes):
    assert envelope.outside(ControllerSettings(**changes)) is None


def test_the_controller_warns_once_at_start_up_and_on_a_change_outside():
    inside = ControllerSettings()
    loop = ControllerLoop(inside, law_from(inside))
    assert loop.log == []
    steep = ControllerSettings(p=1.5)
    loop.configure(steep, law_from(steep))
    assert loop.log == [(WARN, envelope.outside(steep))]
    loop.log.clear()
    loop.configure(steep, law_from(steep))   # the same setting again: said already
    assert loop.log == []
    started = ControllerLoop(steep, law_from(steep))
    assert started.log == [(WARN, envelope.outside(steep))]


def test_a_raw_gain_beside_its_rate_is_said_to_be_unused():
    # issue 18 (the configuration trap): beta set on the defaults (beta_rate 1) was ignored
    # without a word; the loop says so once, at start-up and on the change that sets it
    tuned = ControllerSettings(beta=0.02)
    [(level, message)] = ControllerLoop(tuned, law_from(tuned)).log
    assert level == WARN and message.startswith('beta = 0.02 is not used: beta_rate = 1 sets '
                                                'beta = 0.01 at dt = 0.01 s; set beta_rate:=0.0')
    raw = ControllerSettings(beta=0.02, beta_rate=0.0)
    assert ControllerLoop(raw, law_from(raw)).log == []
    assert law_from(raw).gains.beta == 0.02 and law_from(tuned).gains.beta == 0.01
    loop = ControllerLoop(ControllerSettings(), law_from(ControllerSettings()))
    live = ControllerSettings().changed({'kappa': 0.02})
    loop.configure(live, law_from(live))
    assert [m.split(':')[0] for _, m in loop.log] == ['kappa = 0.02 is not used']
