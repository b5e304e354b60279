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
The envelope the discrete law has flown (docs/envelope.md): p against Δt, on rotorpy.

``FLOWN`` holds, for each (p, Δt) of the campaign ``docs/envelope.yaml`` (both of rotorpy's
vehicles, three cases, the default per-second gains and limits), its worst flight: the largest
tracking error ‖b̃‖ over the second half of its 5 s, the vehicle and the case.
``python -m dftc_ros.sim.envelope`` writes it from the campaign's results;
``test/test_envelope.py`` checks it against ``docs/envelope/results.csv``. The controller
WARNs once, at start-up and on a change, when its setting lies outside (:func:`outside`).
"""

from __future__ import annotations

import math

#: m: a setting whose worst flight strays farther than this in its second half is outside.
LIMIT = 0.1
#: The per-second gains the campaign flew (beta_rate, kappa_rate): other gains are not covered.
RATES = (1.0, 4.18)

# flown:begin (python -m dftc_ros.sim.envelope writes this block)
FLOWN = {
    (1.1, 0.002): (0.07940816472996998, 'crazyflie', 'helix_off_track'),
    (1.1, 0.005): (0.07991162844038445, 'crazyflie', 'helix_off_track'),
    (1.1, 0.01): (0.08015063614984243, 'crazyflie', 'helix_off_track'),
    (1.1, 0.02): (0.07987001221824973, 'crazyflie', 'helix_at_rest'),
    (1.1, 0.05): (0.11111728426699394, 'crazyflie', 'helix_at_rest'),
    (1.1, 0.1): (0.18621258409444616, 'crazyflie', 'helix_at_rest'),
    (1.2, 0.002): (0.06792077523590685, 'crazyflie', 'helix_off_track'),
    (1.2, 0.005): (0.07101692850955922, 'crazyflie', 'helix_off_track'),
    (1.2, 0.01): (0.07399850678290794, 'crazyflie', 'helix_off_track'),
    (1.2, 0.02): (0.07576642421875038, 'crazyflie', 'helix_off_track'),
    (1.2, 0.05): (0.09359968808672052, 'crazyflie', 'helix_at_rest'),
    (1.2, 0.1): (0.18749638709716668, 'crazyflie', 'helix_at_rest'),
    (1.3, 0.002): (0.638451897372939, 'hummingbird', 'helix_at_rest'),
    (1.3, 0.005): (0.26471562548466904, 'hummingbird', 'helix_off_track'),
    (1.3, 0.01): (0.3979779250925011, 'hummingbird', 'helix_at_rest'),
    (1.3, 0.02): (0.5746136758198106, 'hummingbird', 'helix_at_rest'),
    (1.3, 0.05): (0.18340867048261364, 'hummingbird', 'helix_at_rest'),
    (1.3, 0.1): (0.18870054322139204, 'crazyflie', 'helix_at_rest'),
    (1.5, 0.002): (0.3760019893624723, 'crazyflie', 'helix_off_track'),
    (1.5, 0.005): (0.5350033589661708, 'hummingbird', 'helix_at_rest'),
    (1.5, 0.01): (0.718092376931671, 'hummingbird', 'helix_at_rest'),
    (1.5, 0.02): (0.29849033149417903, 'crazyflie', 'helix_off_track'),
    (1.5, 0.05): (0.2971117123762889, 'crazyflie', 'helix_at_rest'),
    (1.5, 0.1): (0.27463018064917866, 'hummingbird', 'helix_at_rest'),
    (1.8, 0.002): (0.6953486448077022, 'crazyflie', 'helix_off_track'),
    (1.8, 0.005): (0.7157002294652638, 'crazyflie', 'helix_off_track'),
    (1.8, 0.01): (0.7397811179893673, 'crazyflie', 'helix_off_track'),
    (1.8, 0.02): (0.5533279190586669, 'hummingbird', 'helix_off_track'),
    (1.8, 0.05): (0.6281716135706666, 'hummingbird', 'helix_off_track'),
    (1.8, 0.1): (0.5238188842465563, 'hummingbird', 'helix_off_track'),
}
# flown:end


def outside(settings) -> str | None:
    """
    Return why the discrete law's ``p`` at ``dt`` lies outside the envelope flown, or None.

    The setting is judged by the nearest flown one (p on its own scale, Δt on a log scale);
    None also where the campaign says nothing: the continuous law, or gains other than the
    per-second ones it flew.
    """
    if (settings.scheme != 'discrete' or not FLOWN
            or (settings.beta_rate, settings.kappa_rate) != RATES):
        return None
    ps = sorted({p for p, _ in FLOWN})
    dts = sorted({dt for _, dt in FLOWN})
    p = min(ps, key=lambda x: abs(x - settings.p))
    dt = min(dts, key=lambda x: abs(math.log(x / settings.dt)))
    error, vehicle, case = FLOWN[(p, dt)]
    if error <= LIMIT:
        return None
    within = [f'{x:g}' for x in ps if FLOWN[(x, dt)][0] <= LIMIT]
    return (f'p = {settings.p:g} at dt = {settings.dt:g} s lies outside the envelope flown on '
            f'rotorpy (docs/envelope.md): at p = {p:g}, dt = {dt:g} s the {vehicle} strayed '
            f'{error * 1e3:.0f} mm from the {case} reference after 2.5 s (more than '
            f'{LIMIT * 1e3:.0f} mm); at dt = {dt:g} s '
            + (f'p = {", ".join(within)} stayed within it' if within
               else 'no p flown stayed within it'))
