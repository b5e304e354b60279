"""What a law reports with each force: the errors and the Lyapunov values of its proof."""

from __future__ import annotations

from typing import NamedTuple

from dftc_ros.core.model import Vector


class Certificate(NamedTuple):
    """The quantities of the stability proof at sample k.

    An immutable record (a named tuple: the laws build one per step, and a tuple is the
    cheapest immutable object CPython makes; a frozen dataclass costs twice as much).

    Attributes
    ----------
    position_error : Vector
        b̃_k = b_k - b^d_k, m (eq. 3).
    velocity_error : Vector
        ṽ_k, m/s: (b̃_{k+1} - b̃_k)/Δt for the discrete law (Lemma 3.2), v_k - v_d(t_k) for the
        sampled continuous one.
    surface : Vector
        l_k of eq. (16) (m) for the discrete law; s_k (m/s) for the continuous one.
    position_lyapunov : float
        V_k = ½ b̃_kᵀ P b̃_k (eq. 5).
    lyapunov : float
        𝒱_k = ½ l_kᵀ l_k (eq. 25), or ½ s_kᵀ s_k for the continuous law.
    lyapunov_next : float
        The law's prediction of 𝒱_{k+1}: 𝓛² 𝒱_k by eqs. (29)-(30) for the discrete law, the
        first-order 𝒱 + Δt·d𝒱/dt for the continuous one.
    saturated : bool
        True when ``max_thrust`` clipped the force; the certificate then does not hold.
    """

    position_error: Vector
    velocity_error: Vector
    surface: Vector
    position_lyapunov: float
    lyapunov: float
    lyapunov_next: float
    saturated: bool = False


class ForceCommand(NamedTuple):
    """A control force F_k (N, world frame, ``m v' = m g + F``) and its certificate.

    An immutable record, a named tuple as :class:`Certificate` is.
    """

    force: Vector
    certificate: Certificate

    @property
    def thrust(self) -> float:
        """f_k = ‖F_k‖, N."""
        fx, fy, fz = self.force
        return (fx * fx + fy * fy + fz * fz) ** 0.5
