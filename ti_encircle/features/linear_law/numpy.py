"""The linear baseline's NumPy stage (``controller.law: linear``, docs/laws.md), written
independently of the Taichi side: the providers ``observer_step``, ``observer_stiffness`` and
``control_law``."""

from __future__ import annotations

import numpy as np

from ...backends.numpy.stages import observer_drift
from ...problem.build import INTEGRAL, PHI

__all__ = ["Stage"]


class Stage:
    """The reference's hooks for one member (batch 1)."""

    def __init__(self, problem):
        sp = problem.features["linear_law"]
        # k_T on the target observer's columns 0..5, k_L on the leader observer's 6..11
        self.k = np.concatenate([np.full(6, sp.k_target), np.full(6, sp.k_leader)])
        self.kp, self.kd, self.ka = sp.kp, sp.kd, sp.ka

    def observer_step(self, co, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """The linear observers' right-hand side (M, 12): ``drift - k z``, the drift of (9),
        (16) unchanged, z their neighbour sums (M, 12)."""
        return observer_drift(x[1:, PHI:INTEGRAL], co.drift_coef) - self.k * z

    def observer_stiffness(self, co, z: np.ndarray) -> float:
        """rho of the explicit sub-step rule, 1/s: ``max_i sum_j |H_ij| max(k_T, k_L)`` (the
        linear observers' rate is ``-k z``); 0 without followers."""
        return 0.0 if z.size == 0 else co.row_abs_sum_max * float(np.max(self.k))

    def control_law(self, co, x: np.ndarray, e: np.ndarray):
        """(u, s, w), (N, 2) each: the PD law ``u = -(kp e_p + kd e_v + ka e_a)`` (m/s^2) on the
        errors e (N, 6) of (18), (19); s = e_a + I the surface (20) with its integral I left at
        its initial value (rate w = 0)."""
        u = -(self.kp * e[:, 0:2] + self.kd * e[:, 2:4] + self.ka * e[:, 4:6])
        s = e[:, 4:6] + x[:, INTEGRAL:INTEGRAL + 2]
        return u, s, np.zeros_like(u)
