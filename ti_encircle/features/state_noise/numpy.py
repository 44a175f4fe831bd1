"""The own-state noise's NumPy stage (``vehicle.state_noise``, docs/laws.md), written
independently of the Taichi side from the same streams (:mod:`ti_encircle.core.streams`' NumPy
Philox and ziggurat): the provider ``own_noise``."""

from __future__ import annotations

import numpy as np

from ...core.streams import normals12
from .spec import CH_STATE_NOISE

__all__ = ["Stage", "state_noise"]


def state_noise(spec, member: int, step: int, n_agents: int) -> np.ndarray:
    """n_i(k) of every agent of one member at outer step k, (N, 6), m, m/s, m/s^2.

    Column order (p_x, p_y, v_x, v_y, a_x, a_y): Gaussians 0..5 of ``normals12(seed, member, k,
    i, 0, CH_STATE_NOISE)`` (the first Philox block's four words, then two of the second's),
    times the std of the column's level.
    """
    g = normals12(spec.seed, member, step, np.arange(n_agents), 0, CH_STATE_NOISE)[:, :6]
    return g * spec.column_std()


class Stage:
    """The reference's hooks for one member (batch 1): ``before_step`` (draws step k's noise,
    held over its sub-steps) and the provider ``own_noise``."""

    def __init__(self, problem):
        self.spec = problem.features["state_noise"]
        self.member = int(self.spec.members(1)[0])
        self.n = problem.n_agents
        self.noise = np.zeros((self.n, 6))

    def before_step(self, k, x, target, co) -> None:
        self.noise = state_noise(self.spec, self.member, k, self.n)

    def own_noise(self) -> np.ndarray:
        """n(k) of every agent at the current outer step, (N, 6): what each agent's
        measurement of its own (p, v, a) adds to the true state."""
        return self.noise
