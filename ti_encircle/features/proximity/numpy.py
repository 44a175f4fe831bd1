"""Proximity and avoidance in the NumPy reference's step (issue #11, docs/collisions.md).

:class:`ProximityTracker` measures, with :func:`.numpy_pairs.proximity_reference` (SciPy's k-d
tree; no code shared with the Taichi grid), the state at the start of every outer step k and
keeps the run's statistics (closest pair over all steps with its step, steps with a collision,
the most colliding pairs at one step, the first such step); with avoidance on it also gives the
push (N, 2), m/s^2, that the schemes add to the control (21), recomputed at every sub-step's state.
:class:`Stage` is the feature's NumPy stage: it measures in its host hooks and adds the push in
its ``control`` hook (and holds the integral of (20) in ``integral_rate``).
"""

from __future__ import annotations

import math

import numpy as np

from ...backends.contract import CollisionStats
from .numpy_pairs import proximity_reference

__all__ = ["ProximityTracker", "Stage"]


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
        #: the last measured outer step's closest distance (m) and colliding pairs
        self.last = (math.inf, 0)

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
        self.last = (d, nc)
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


class Stage:
    """Proximity's NumPy stage (B = 1): host hooks ``before_step`` (measure outer step k),
    ``before_substep`` (the push of a later sub-step's state), ``raw_fields``; folds ``control``
    (the push added to (21)) and ``integral_rate`` (``safety.hold_integral``).

    Parameters
    ----------
    problem : Problem
        With ``problem.proximity`` set.
    """

    def __init__(self, problem):
        self.tracker = ProximityTracker(problem.proximity)
        #: (R, 2): per record, the closest pair's distance (m) and the colliding pairs
        self.rec = np.full((len(problem.record_steps), 2), np.nan)
        #: the push (N, 2), m/s^2, of the state being evaluated; None without avoidance
        self.push = None

    def before_step(self, k: int, x: np.ndarray, target: np.ndarray, co) -> None:
        """Outer step k's state merged into the statistics; its push kept."""
        self.push = self.tracker.measure(x, target, k)

    def before_substep(self, x: np.ndarray, target: np.ndarray) -> None:
        """The push of a later sub-step's state (not merged)."""
        self.push = self.tracker.push(x, target)

    def control(self, u: np.ndarray) -> np.ndarray:
        """(21) plus the push, (N, 2), m/s^2 (``u`` itself without avoidance)."""
        return u if self.push is None else u + self.push

    def integral_rate(self, w: np.ndarray) -> np.ndarray:
        """The rate of the integral of (20), (N, 2): zero for every agent whose push is not zero
        where ``safety.hold_integral`` holds it, else ``w`` itself."""
        if not self.tracker.hold or self.push is None:
            return w
        return np.where(np.any(self.push != 0.0, axis=1)[:, None], 0.0, w)

    def record(self, ri: int, x: np.ndarray, ref: np.ndarray) -> None:
        """Record ``ri`` of the collisions over time: the closest distance (m) and the colliding
        pairs of the outer step just measured (the recorded state)."""
        self.rec[ri] = self.tracker.last

    def raw_fields(self) -> dict:
        """``collisions``: the run's :class:`~ti_encircle.backends.contract.CollisionStats`;
        ``min_distance`` (1, R) m and ``colliding_pairs`` (1, R) per record."""
        one = lambda v: np.asarray(v)[None]  # noqa: E731  the batch axis B = 1
        return {"collisions": CollisionStats(**{k: one(v) for k, v in self.tracker.stats().items()}),
                "min_distance": self.rec[None, :, 0].copy(),
                "colliding_pairs": self.rec[None, :, 1].astype(np.int64)}
