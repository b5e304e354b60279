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
Where the certificate is judged: each answered sample becomes a level and a reason.

The controller node reports what :class:`CertificateMonitor` says on /diagnostics: OK while
𝒱 does not rise beyond float noise between consecutive samples, WARN when it does, when a
sample was lost (𝒱_k - 𝒱_{k-1} is only formed from consecutive samples) or when the force
was limited (the certificate does not hold while clipped).
"""

from __future__ import annotations

import collections
from dataclasses import dataclass

#: Levels, the bytes of diagnostic_msgs/DiagnosticStatus.
OK, WARN, ERROR = 0, 1, 2

#: 𝒱 may rise by this much from rounding alone: relative to 𝒱_k, or absolute (Table I's
#: discrete runs rise by at most 4e-26; "machine precision" is taken as 1e-20).
FLOAT_NOISE = 1e-9
FLOAT_NOISE_ABSOLUTE = 1e-20


@dataclass(frozen=True)
class Verdict:
    """What one sample says of the certificate: a level, a stable code, a reason, 𝒱_k - 𝒱_{k-1}."""

    level: int
    code: str
    message: str
    rise: float


class CertificateMonitor:
    """Judges the certificate sample by sample; :meth:`restart` after a failsafe or a reset."""

    def __init__(self):
        self.last_k: int | None = None
        self.last_lyapunov: float | None = None
        self.gaps = 0

    def restart(self) -> None:
        """Forget 𝒱_{k-1}: the recursion restarts from the next sample."""
        self.last_lyapunov = None

    def judge(self, k: int, lyapunov: float, saturated: bool, t: float,
              recovering: bool = False) -> Verdict:
        """
        Return the verdict on sample k (at t s) with 𝒱_k = ``lyapunov``.

        ``recovering`` says the sample ends an ERROR or a failsafe, whose gap is no news.
        """
        consecutive = self.last_k is not None and k == self.last_k + 1
        gap = self.last_k is not None and k > self.last_k + 1
        self.gaps += gap
        rise = (lyapunov - self.last_lyapunov
                if consecutive and self.last_lyapunov is not None else 0.0)
        self.last_k, self.last_lyapunov = k, lyapunov
        if saturated:
            return Verdict(WARN, 'clipped', 'force clipped at max_thrust or max_tilt: the FTS '
                           'certificate does not hold while clipped, so a rise of V is expected',
                           rise)
        if gap and not recovering:
            return Verdict(WARN, 'gap', 'sample gap: samples were lost before this one (its '
                           'time is the value t); the law restarts from it', rise)
        if rise > max(FLOAT_NOISE * lyapunov, FLOAT_NOISE_ABSOLUTE):
            return Verdict(WARN, 'lyapunov_rise', 'Lyapunov value increased beyond float noise '
                           '(by the value V_rise)', rise)
        return Verdict(OK, 'recovered' if recovering else 'tracking',
                       'recovered: tracking' if recovering else 'tracking', rise)


class Quantiles:
    """p50 and p99 of the last ``window`` durations (ns), in µs."""

    def __init__(self, window: int = 1000):
        self.samples = collections.deque(maxlen=window)

    def add(self, ns: int) -> None:
        self.samples.append(ns)

    def report(self, name: str) -> dict:
        """{name_p50_us, name_p99_us}, or {} before the first sample."""
        if not self.samples:
            return {}
        ordered = sorted(self.samples)
        return {f'{name}_p50_us': round(ordered[len(ordered) // 2] * 1e-3, 1),
                f'{name}_p99_us': round(ordered[int(0.99 * (len(ordered) - 1))] * 1e-3, 1)}
