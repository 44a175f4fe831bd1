"""Communication's NumPy stage: the links of one reference run, with its dropout and its switching
graphs (docs/communication.md, "How this plugs into the step", explicit scheme).

The per-step rules are :class:`.numpy.ReferenceLinks`' (and the switching graphs
:class:`~ti_encircle.features.switching.numpy.ReferenceSwitching`'); this stage calls them at the
points of the reference's step, as the Taichi stage (:mod:`.hooks`) does on its side: the slots,
the graph and the step's packets before each outer step, the neighbour sums of (9), (16) from
what was received, the dropped followers left out of the observer metrics.
"""

from __future__ import annotations

import numpy as np

from ..switching.numpy import ReferenceSwitching
from .numpy import ReferenceLinks

__all__ = ["Stage"]


class Stage:
    """Communication's hooks for one member (B = 1): host hooks ``before_step`` and
    ``raw_fields``, the provider ``residuals`` and the fold ``observer_metrics``.

    Parameters
    ----------
    problem : Problem
        With ``problem.comm`` set (a :class:`.spec.CommSpec`).
    """

    def __init__(self, problem):
        self.links = ReferenceLinks(problem)
        self.switch = None if problem.comm.switching is None else \
            ReferenceSwitching(problem, self.links)
        self.n_steps = int(problem.n_steps)

    def before_step(self, k: int, x: np.ndarray, target: np.ndarray, co) -> None:
        """Outer step k from the state ``x`` (N, 20), ``target`` (6,): dropout's reassigned
        slots and the switching graph into ``co``, then the step's packets (counted for the
        steps 0 .. n_steps - 1)."""
        self.links.apply_slots(k, co)
        if self.switch is not None:
            self.switch.apply(k, x, co)
        self.links.step(k, x, target, count=k < self.n_steps)

    def residuals(self, x: np.ndarray, target: np.ndarray) -> np.ndarray:
        """(M, 12) neighbour sums of (9), (16) from what each follower received."""
        return self.links.residuals(x, target)

    def observer_metrics(self, k: int, terr: np.ndarray, lerr: np.ndarray) -> None:
        """A dropped follower leaves the observer metrics (its errors zeroed in place)."""
        self.links.drop_errors(k, terr, lerr)

    def raw_fields(self) -> dict:
        """``links``: (delivered, sent) packets, (1,) int each; ``switching``: the graph record
        (1,) str, or None without switching."""
        return {"links": (np.array([self.links.delivered]), np.array([self.links.sent])),
                "switching": None if self.switch is None else self.switch.record()}
