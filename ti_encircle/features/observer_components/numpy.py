"""Optional records of the NumPy reference: the observers' error components (``output.observer_components``).

:class:`ComponentRecorder` holds, for every record, each follower's target-observer (9) error
phi - x_T and leader-observer (16) error hat - x_0 per level (p, v, a) and axis (x, y). Written
independently of the Taichi engine's :mod:`.taichi`; the schemes call
:meth:`ComponentRecorder.record` where they record the error norms, with the same state.
"""

from __future__ import annotations

import numpy as np

from ...problem.build import INTEGRAL, PHI, Problem

__all__ = ["ComponentRecorder"]


class ComponentRecorder:
    """The component records of one run (B = 1).

    Parameters
    ----------
    n_records : int
        R, the number of records.
    n_followers : int
        M.

    Attributes
    ----------
    target, leader : ndarray, shape (R, M, 3, 2)
        phi_l - x_T,l and hat_l - x_0,l, l = p, v, a (m, m/s, m/s^2), axes x, y.
    """

    def __init__(self, n_records: int, n_followers: int):
        self.target = np.empty((n_records, n_followers, 3, 2))
        self.leader = np.empty((n_records, n_followers, 3, 2))

    @classmethod
    def for_problem(cls, problem: Problem, n_records: int) -> ComponentRecorder | None:
        """A recorder if ``problem.observer_components``, else None (nothing recorded)."""
        if not getattr(problem, "observer_components", False):
            return None
        return cls(n_records, problem.n_followers)

    def record(self, ri: int, x: np.ndarray, ref: np.ndarray) -> None:
        """Record ``ri``: ``x`` (N, 20) the state, ``ref`` (12,) = (x_T, x_0[0:6]), what the two
        observers estimate (the arguments of :func:`ti_encircle.backends.numpy.stages.observer_errors`)."""
        m = x.shape[0] - 1
        d = (x[1:, PHI:INTEGRAL] - ref[None, :]).reshape(m, 2, 3, 2)  # follower, observer, level, axis
        self.target[ri] = d[:, 0]
        self.leader[ri] = d[:, 1]

    def arrays(self) -> dict[str, np.ndarray]:
        """The :class:`~ti_encircle.backends.contract.RawRun` fields (without the batch axis)."""
        return {"target_obs_components": self.target, "leader_obs_components": self.leader}
