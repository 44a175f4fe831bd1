"""The disturbance's NumPy stage: d_i(t) for every agent, from the same streams, independently of
the Taichi side (:mod:`ti_encircle.core.streams`' NumPy Philox)."""

from __future__ import annotations

import math

import numpy as np

from ...core.streams import uniform_pair
from .spec import CH_DISTURBANCE

__all__ = ["Stage", "disturbance"]


def disturbance(spec, member: int, t: float, n_agents: int) -> np.ndarray:
    """d(t) of every agent of one member, (N, 2), m/s^2 (docs/disturbance.md)."""
    step = math.floor(t / spec.period) if spec.kind == 2 else 0
    u = uniform_pair(spec.seed, member, step, np.arange(n_agents), 0, CH_DISTURBANCE)
    ang = 2.0 * math.pi * u[:, 1]
    mag = np.full(n_agents, spec.bound)
    if spec.kind == 1:
        ang = spec.omega * t + ang
    elif spec.kind == 2:
        mag = spec.bound * np.sqrt(u[:, 0])
    return np.stack([mag * np.cos(ang), mag * np.sin(ang)], axis=-1)


class Stage:
    """The reference's hooks for one member (batch 1): ``plant_input(t, u)``."""

    def __init__(self, problem):
        self.spec = problem.features["disturbance"]
        self.member = int(self.spec.members(1)[0])
        self.n = problem.n_agents

    def plant_input(self, t: float, u: np.ndarray) -> np.ndarray:
        """u + d(t), (N, 2), m/s^2: what the plant (1) receives."""
        return u + disturbance(self.spec, self.member, t, self.n)
