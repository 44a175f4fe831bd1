"""The NumPy reference's switching graphs (issue 13), written apart from the engine's
(:mod:`.taichi`).

The reference runs one member at a time, so it keeps that member's own graph: at every switch
step k it computes the member's edges (the schedule's active graph, or, for proximity, every
follower pair closer than R_c from a dense distance matrix of the positions at the start of step
k; the engine uses a k-d tree) and gives them to :meth:`ti_encircle.features.communication.numpy.ReferenceLinks.rewire`, which
rebuilds its link list: links that persist keep their held value and Gilbert-Elliott state,
links that appear start as at k = 0. The sub-step rule's row sum bound becomes
``max_i (2 d_i + a_i0)`` of the new graph.
"""

from __future__ import annotations

import numpy as np

from .spec import GraphLogs

__all__ = ["ReferenceSwitching", "dense_proximity_edges"]


def dense_proximity_edges(positions: np.ndarray, radius: float) -> np.ndarray:
    """(E, 2) follower pairs (numbers 1..M, i < j, sorted) at a distance < ``radius``, from the
    full (M, M) distance matrix (memory M^2 floats: the reference's sizes)."""
    p = np.asarray(positions, np.float64)
    d2 = ((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=2)
    i, j = np.nonzero(np.triu(d2 < radius * radius, k=1))
    return np.stack([i + 1, j + 1], axis=1).astype(np.int64)


class ReferenceSwitching:
    """One reference run's switching graphs.

    Parameters
    ----------
    problem : Problem
        B = 1, with ``problem.comm.switching`` set.
    links : ReferenceLinks
        The run's links (rewired at each switch step).
    """

    def __init__(self, problem, links):
        self.spec = problem.comm.switching
        self.links = links
        drop = links.drop
        self.log = GraphLogs(self.spec, problem.record_steps, problem.n_steps, 1,
                             None if drop is None else drop[None])
        self.a0 = np.asarray(problem.a0, np.float64)

    def edges(self, k: int, x: np.ndarray) -> np.ndarray:
        """The member's (E, 2) follower edges from step k on, from the state ``x`` (N, 20)."""
        sp_ = self.spec
        if sp_.kind == "schedule":
            return sp_.graphs[(k // sp_.period) % len(sp_.graphs)]
        return dense_proximity_edges(x[1:, 0:2], sp_.radius)

    def apply(self, k: int, x: np.ndarray, co) -> None:
        """At a switch step k: the new graph into the links and the row sum bound into ``co``."""
        if k % self.spec.period:
            return
        e = self.edges(k, x)
        self.log.switch(k, [e])
        self.links.rewire(e)
        deg = np.zeros(len(self.a0))
        np.add.at(deg, e.reshape(-1) - 1, 1.0)
        co.row_abs_sum_max = float(np.max(2.0 * deg + self.a0))

    def record(self) -> np.ndarray:
        """(1,) str: the graph record (``RawRun.switching``)."""
        return self.log.finish()
