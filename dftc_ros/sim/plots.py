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

"""Figures of the paper (Figs. 1-4) and the ΔV_max-against-Δt sweep, as PNG files."""

from __future__ import annotations

from pathlib import Path

from dftc_ros.core.laws import SCHEME_TITLES
from dftc_ros.core.model import norm
from dftc_ros.core.simulate import Run
import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402, I100 - after the backend is chosen

COMPONENTS = (('x', 'tab:blue'), ('y', 'tab:orange'), ('z', 'tab:green'))


def plot_run(run: Run, title: str, path) -> None:
    """
    Position errors, velocity errors, ‖b̃‖ and 𝒱 (log), and thrust over time of a run.

    ``run`` is a one-vehicle :class:`Run` with its series recorded.
    """
    t = run.t
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 10.0), sharex=True)
    for axis, signal, label in ((axes[0], run.position_error, 'position error b̃ (m)'),
                                (axes[1], run.velocity_error, 'velocity error ṽ (m/s)')):
        for i, (comp, colour) in enumerate(COMPONENTS):
            axis.plot(t, signal[:, i], color=colour, label=comp)
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
        axis.legend(loc='upper right', ncol=3)
    error, lyapunov = norm(run.position_error), run.lyapunov
    floor = 1e-300  # exact zeros drawn at the bottom of the log axis
    axes[2].semilogy(t, np.maximum(error, floor), color='tab:purple', label='‖b̃‖ (m)')
    axes[2].semilogy(t, np.maximum(lyapunov, floor), color='tab:gray',
                     label=r'$\mathcal{V}_k$')
    positive = np.concatenate([error[error > 0], lyapunov[lyapunov > 0]])
    axes[2].set_ylim(bottom=max(1e-40, min(positive.min(initial=1.0), 1e-3) / 10))
    axes[2].set_ylabel('log scale')
    axes[2].grid(True, which='both', alpha=0.3)
    axes[2].legend(loc='upper right', ncol=2)
    axes[3].plot(t, norm(run.force), color='tab:red')
    axes[3].set_ylabel('thrust ‖F‖ (N)')
    axes[3].set_xlabel('t (s)')
    axes[3].grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sweep(sweep: dict, path) -> None:
    """ΔV_max against Δt for each scheme; diverged runs drawn as red crosses at the top."""
    fig, axis = plt.subplots(figsize=(7.5, 4.8))
    floor = 1e-40
    markers = {'discrete': 'o', 'continuous': 's'}
    tops = [r['dV_max'] for rows in sweep.values() for r in rows
            if not r['diverged'] and r['dV_max']]
    top = max(tops) * 30 if tops else 1.0
    for scheme, rows in sweep.items():
        name = SCHEME_TITLES.get(scheme, scheme)
        ok = [r for r in rows if not r['diverged']]
        axis.loglog([r['dt'] for r in ok], [max(r['dV_max'], floor) for r in ok],
                    marker=markers.get(scheme, 'o'), label=name)
        bad = [r for r in rows if r['diverged']]
        if bad:
            axis.loglog([r['dt'] for r in bad], [top] * len(bad), 'x', color='red',
                        markersize=9, label=f'{name}: diverged')
    axis.axhline(floor, color='grey', lw=0.8, ls=':')
    axis.text(0.005, floor * 3,
              r'no increase of $\mathcal{V}$ at all ($\Delta\mathcal{V}_{max}$ = 0) is drawn here',
              fontsize=8, color='grey')
    axis.set_xlabel('Δt (s), log scale')
    axis.set_ylabel(r'$\Delta\mathcal{V}_{max} = \max(\mathcal{V}_{k+1} - \mathcal{V}_k > 0)$')
    axis.set_title('Largest increase of the Lyapunov value against the sampling period')
    axis.grid(True, which='both', alpha=0.3)
    axis.legend(loc='center right')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_paths(directory) -> dict:
    """Where the four paper figures go: {(scheme, dt): path}."""
    directory = Path(directory)
    return {('discrete', 0.01): directory / 'fig1_discrete_dt0.01.png',
            ('continuous', 0.01): directory / 'fig2_continuous_dt0.01.png',
            ('discrete', 0.05): directory / 'fig3_discrete_dt0.05.png',
            ('continuous', 0.05): directory / 'fig4_continuous_dt0.05.png'}
