"""The rotation's NumPy stage: the rotating slots (``controller.omega``, docs/maneuver.md).

Written independently of the Taichi kernels (:mod:`ti_encircle.features.target_input.taichi`): the
rotation in complex form, the leader's offset ``z(t) = z0 e^(i omega t)`` with ``z0 = l e^(i
theta0)`` and its derivatives ``(i omega)^k z``, follower i's slot turned by ``e^(2 pi i i / N)``.
The leader's errors (18) are taken against its turning slot (the provider ``leader_errors``, and
``leader_implicit`` for the implicit leader step) and the rotation's feed-forward is added to (21)
(the fold ``feedforward``); a run with ``controller.omega = 0`` has no such stage and evaluates the
paper's expressions unchanged.
"""

from __future__ import annotations

import numpy as np

from ...problem.build import COS, PHI, PSI, SIN, Problem

__all__ = ["Stage"]


class Stage:
    """The rotating slots of one problem (B = 1).

    Parameters
    ----------
    problem : Problem
        With ``problem.omega != 0``.
    """

    def __init__(self, problem: Problem):
        self.omega = float(problem.omega)
        self.r = float(problem.r)
        off = np.asarray(problem.leader_offset[0], dtype=np.float64)
        self.z0 = complex(off[0], off[1])
        p = np.asarray(problem.params[0], dtype=np.float64)
        self.turn = p[1:, COS] + 1j * p[1:, SIN]  # e^(2 pi i i / N), (M,)

    def slots_changed(self, cos: np.ndarray, sin: np.ndarray) -> None:
        """The followers' slots reassigned (dropout with ``reassign``): ``cos``, ``sin`` (M,)."""
        self.turn = cos + 1j * sin

    def slot_reference(self, t: float) -> np.ndarray:
        """``(d, d', d'')`` of the leader's slot at t, (6,): ``(i omega)^k z0 e^(i omega t)``."""
        iw = 1j * self.omega
        z = self.z0 * np.exp(iw * t)
        levels = (z, iw * z, iw * iw * z)
        return np.array([c for q in levels for c in (q.real, q.imag)])

    def leader_errors(self, x: np.ndarray, target: np.ndarray, t: float) -> np.ndarray:
        """(18) against the rotating slot at t: ``(x_0 - x_T) - (d, d', d'')(t)``, (6,)."""
        return (x[0, 0:6] - target) - self.slot_reference(t)

    def leader_implicit(self, a_nom0: np.ndarray, target_new: np.ndarray,
                        integral_new0: np.ndarray, t: float, h: float) -> np.ndarray:
        """The implicit leader's sliding variable at k + 1 without the sign term, (2,): its
        acceleration error against the slot's ``d''(t + h)`` plus the new integral."""
        return (a_nom0 - target_new[4:6] - self.slot_reference(t + h)[4:6]) + integral_new0

    def feedforward_terms(self, x: np.ndarray, t: float) -> np.ndarray:
        """The rotation's feed-forward of (21), ``f = -(omega^2 / r)(i omega + r) d``, (N, 2).

        The leader's ``d`` is its exact offset ``z(t)``; follower i's its estimate turned to its
        slot, ``e^(2 pi i i / N) ((p_hat - phi_p)_x + i (p_hat - phi_p)_y)``.
        """
        w, r = self.omega, self.r
        d = np.empty(x.shape[0], dtype=complex)
        d[0] = self.z0 * np.exp(1j * w * t)
        est = x[1:, PSI:PSI + 2] - x[1:, PHI:PHI + 2]
        d[1:] = self.turn * (est[:, 0] + 1j * est[:, 1])
        f = -(w * w / r) * (1j * w + r) * d
        return np.column_stack([f.real, f.imag])

    def feedforward(self, co, x: np.ndarray, t: float, u: np.ndarray) -> np.ndarray:
        """(21) plus the rotation's feed-forward, (N, 2), m/s^2."""
        return u + self.feedforward_terms(x, t)
