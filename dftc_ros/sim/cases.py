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
The paper's cases, the bundled config/ folder, and the settings of one case.

One place for what ``dftc_sim``, ``dftc_monte_carlo`` and ``bench/`` share: the three cases
of Table I (file, Δt, t_f), the schemes, the Δt sweep, and where the bundled parameter files
are found (the source tree, a pip install, a colcon install). Imports neither rclpy nor
another module of ``dftc_ros.sim``.
"""

from __future__ import annotations

from pathlib import Path
import sys

from dftc_ros.config import load_params, with_overrides
from dftc_ros.core.laws import LAWS
from dftc_ros.sim import UsageError
import numpy as np

#: Table I of the paper: (bundled parameter file, Δt in s, t_f in s).
PAPER_CASES = (('paper_dt0p01.yaml', 0.01, 5.0), ('paper_dt0p05.yaml', 0.05, 10.0),
               ('paper_dt0p1.yaml', 0.1, 30.0))
#: The schemes, in the order of Table I's rows.
SCHEMES = tuple(LAWS)
#: Δt of the ΔV_max-against-Δt sweep, s: 24 steps, log-spaced 0.005 ... 0.2.
SWEEP_STEPS = tuple(float(x) for x in np.round(np.geomspace(0.005, 0.2, 24), 6))


def config_dir() -> Path:
    """
    Find the folder holding the bundled configs: the source tree's or the installed share/.

    Raises
    ------
    UsageError
        If no such folder is found.

    """
    here = Path(__file__).resolve()
    share = Path('share') / 'dftc_ros' / 'config'
    candidates = [here.parents[2] / 'config', Path(sys.prefix) / share]  # source, pip
    candidates += [parent / share for parent in here.parents]          # colcon install/
    for candidate in candidates:
        if (candidate / PAPER_CASES[0][0]).exists():
            return candidate
    raise UsageError('cannot find the bundled config/ folder; pass --params-file')


def resolve_params_file(name) -> Path:
    """Resolve a path, as given, or a bundled config's file name (``paper_dt0p05.yaml``)."""
    path = Path(name)
    if path.exists() or path.is_absolute() or len(path.parts) > 1:
        return path
    return config_dir() / path


def case_params(params_file, **overrides) -> dict:
    """
    {node: settings} of a parameter file (a path or a bundled name), with overrides.

    ``overrides`` are parameter names and values set in every node that declares them
    (``dt``, ``t_final``, ``scheme``, ``p``, ...); a value of None leaves the file's.
    """
    return with_overrides(load_params(resolve_params_file(params_file)), overrides)
