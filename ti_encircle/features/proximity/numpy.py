"""Proximity and avoidance in the NumPy reference's step (issue #11, docs/collisions.md).

:class:`ProximityTracker` measures, with :func:`.numpy_pairs.proximity_reference` (SciPy's k-d
tree; no code shared with the Taichi grid), the state at the start of every outer step k and
keeps the run's statistics (closest pair over all steps with its step, steps with a collision,
the most colliding pairs at one step, the first such step); with avoidance on it also gives the
push (N, 2), m/s^2, that the schemes add to the control (21), recomputed at every sub-step's state.
"""

from __future__ import annotations

import math

import numpy as np

from .numpy_pairs import proximity_reference

__all__ = ["ProximityTracker"]


class ProximityTracker:
    """The proximity of one run (B = 1).

    Parameters
    ----------
    spec : ProximitySpec
        ``problem.proximity`` (:class:`.config.ProximitySpec`).
    """

    def __init__(self, spec):
        self.spec = spec
        self.avoid = bool(spec.avoid)
        #: hold the integral of (20) while an agent is pushed (``safety.hold_integral``)
        self.hold = bool(spec.avoid and spec.hold_integral)
        self._kw = spec.kwargs()
        self.min_distance = math.inf
        self.pair = (-1, -1)
        self.min_step = -1
        self.steps = 0
        self.max_pairs = 0
        self.first_step = -1

    def _query(self, x: np.ndarray, target: np.ndarray) -> dict:
        return proximity_reference(x[None, :, :4], target[None, :4], **self._kw)  # p, v

    def measure(self, x: np.ndarray, target: np.ndarray, k: int):
        """Outer step k's state (x (N, 20), target (6,)): merged into the statistics. Returns
        the push (N, 2), m/s^2, with avoidance on, else None."""
        res = self._query(x, target)
        d = float(res["min_distance"][0])
        if d < self.min_distance:  # strictly: the first step keeps a tie
            self.min_distance = d
            self.pair = (int(res["pair"][0, 0]), int(res["pair"][0, 1]))
            self.min_step = int(k)
        nc = int(res["n_collisions"][0])
        if nc > 0:
            self.steps += 1
            self.max_pairs = max(self.max_pairs, nc)
            if self.first_step < 0:
                self.first_step = int(k)
        return res["acc"][0] if self.avoid else None

    def push(self, x: np.ndarray, target: np.ndarray):
        """The push (N, 2), m/s^2, of a sub-step's state (not merged); None without avoidance."""
        return self._query(x, target)["acc"][0] if self.avoid else None

    def stats(self) -> dict:
        """The ``collision_*`` statistics of :class:`~ti_encircle.backends.contract.CollisionStats`
        (Python scalars)."""
        return {"collision_min_distance": float(self.min_distance),
                "collision_pair_i": self.pair[0], "collision_pair_j": self.pair[1],
                "collision_min_step": self.min_step, "collision_steps": self.steps,
                "collision_max_pairs": self.max_pairs, "collision_first_step": self.first_step}
