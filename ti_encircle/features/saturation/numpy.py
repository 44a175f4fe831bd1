"""The saturation's NumPy stage (``vehicle.max_accel``, docs/laws.md), written independently of
the Taichi side: ``filter_input`` (|u_i| <= u_max by norm) and ``integral_rate`` (held while
saturated)."""

from __future__ import annotations

import numpy as np

__all__ = ["Stage"]


class Stage:
    """The reference's hooks for one member (batch 1)."""

    def __init__(self, problem):
        self.u_max = float(problem.features["saturation"].u_max)
        self.on = np.zeros(problem.n_agents, dtype=bool)

    def filter_input(self, x: np.ndarray, target: np.ndarray, t: float, u: np.ndarray):
        """u (N, 2), m/s^2, scaled by ``u_max / |u_i|`` on the rows where ``|u_i| > u_max``."""
        n2 = u[:, 0] * u[:, 0] + u[:, 1] * u[:, 1]
        self.on = n2 > self.u_max * self.u_max
        out = u.copy()
        scale = self.u_max / np.sqrt(n2[self.on])
        out[self.on] = u[self.on] * scale[:, None]
        return out

    def integral_rate(self, w: np.ndarray) -> np.ndarray:
        """The rate of the integral of (20), (N, 2): 0 on the saturated rows (anti-windup)."""
        return np.where(self.on[:, None], 0.0, w)
