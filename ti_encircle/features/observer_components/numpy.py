"""The observer components' NumPy stage (``output.observer_components``): the observers' errors
per level and axis recorded.

:class:`Stage` holds, for every record, each follower's target-observer (9) error phi - x_T and
leader-observer (16) error hat - x_0 per level (p, v, a) and axis (x, y). Written independently
of the Taichi engine's :mod:`.taichi`; the schemes call its ``record`` hook where they record the
error norms, with the same state.
"""

from __future__ import annotations

import numpy as np

from ...problem.build import INTEGRAL, PHI, Problem

__all__ = ["Stage"]


class Stage:
    """The component records of one run (B = 1): hooks ``record``, ``raw_fields``.

    Parameters
    ----------
    problem : Problem
        With ``observer_components`` set; R = ``len(problem.record_steps)`` records of its M
        followers.

    Attributes
    ----------
    target, leader : ndarray, shape (R, M, 3, 2)
        phi_l - x_T,l and hat_l - x_0,l, l = p, v, a (m, m/s, m/s^2), axes x, y.
    """

    def __init__(self, problem: Problem):
        n_records, n_followers = len(problem.record_steps), problem.n_followers
        self.target = np.empty((n_records, n_followers, 3, 2))
        self.leader = np.empty((n_records, n_followers, 3, 2))

    def record(self, ri: int, x: np.ndarray, ref: np.ndarray) -> None:
        """Record ``ri``: ``x`` (N, 20) the state, ``ref`` (12,) = (x_T, x_0[0:6]), what the two
        observers estimate (the arguments of :func:`ti_encircle.backends.numpy.stages.observer_errors`)."""
        m = x.shape[0] - 1
        d = (x[1:, PHI:INTEGRAL] - ref[None, :]).reshape(m, 2, 3, 2)  # follower, observer, level, axis
        self.target[ri] = d[:, 0]
        self.leader[ri] = d[:, 1]

    def raw_fields(self) -> dict[str, np.ndarray]:
        """The :class:`~ti_encircle.backends.contract.RawRun` fields (batch axis B = 1)."""
        return {"target_obs_components": self.target[None],
                "leader_obs_components": self.leader[None]}
