"""Figures of merit of a run: ΔV_max (eq. 35), final error, peak thrust, settling time."""

from __future__ import annotations

import numpy as np


def dv_max(lyapunov) -> float:
    """ΔV_max of eq. (35): the largest positive 𝒱_{k+1} - 𝒱_k; 0.0 if 𝒱 never increases."""
    values = np.asarray(lyapunov, dtype=float)
    if values.size < 2:
        return 0.0
    diffs = np.diff(values)
    diffs = diffs[np.isfinite(diffs)]
    positive = diffs[diffs > 0.0]
    return float(positive.max()) if positive.size else 0.0


def settling_time(t, position_error, tolerance: float = 1e-6):
    """First t_k after which ‖b̃_j‖ ≤ ``tolerance`` (m) for every j ≥ k; None if never."""
    t = np.asarray(t, dtype=float)
    norms = np.linalg.norm(np.asarray(position_error, dtype=float), axis=1)
    outside = np.nonzero(~(norms <= tolerance))[0]
    if outside.size == 0:
        return float(t[0]) if t.size else None
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < t.size else None
