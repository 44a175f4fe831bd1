"""The leader feed-forward's NumPy stage: the followers' feed-forward of the leader's input,
``controller.leader_feedforward`` (issue 28).

Differentiating the follower's acceleration error (19) with converged observers gives
``e_ai' = -r e_ai + r u_i - r (I - R_i) u_T - r R_i u_0`` (docs/maneuver.md, section 3.3): the
leader's input u_0 drives every follower's sliding variable (20). The paper's proof drops
``-r R_i u_0``; a follower cannot know u_0, but it can compute the leader's control (21) without
its switching term from its own estimates of the leader (16) and of the target (9):

    e^_p0 = (p^_i - phi_p,i) - l (cos theta0, sin theta0),  e^_v0 = v^_i - phi_v,i,
    e^_a0 = a^_i - phi_a,i,
    u^_0 = e^_a0 - (k3_0 e^_a0 + k2_0 e^_v0 + k1_0 e^_p0) / r,

with the leader's gains k1_0, k2_0, k3_0 (configuration constants), and its (21) becomes
``u_i = e_ai - w_i / r - (sigma_i / r) sign(s_i) + R_i u^_0``. The leader starts on its surface
(s_0(0) = e_a0(0) + 0 = 0 for a_0(0) = a_T(0)) and, without a target input, stays there, so its
switching term is zero and u^_0 = u_0 once the observers have converged. With a target input the
leader's equivalent switching term carries u_T, which the followers do not know.

The Taichi kernels compute the same (:func:`ti_encircle.backends.taichi.stages.func_leader_feedforward`)
in the same order of operations; :class:`Stage` adds it to (21) at the ``feedforward`` point.
Units: m/s^2.
"""

from __future__ import annotations

import numpy as np

from ...problem.build import PHI, PSI

__all__ = ["leader_feedforward", "Stage"]


def leader_feedforward(x: np.ndarray, co) -> np.ndarray:
    """``R_i u^_0`` of every follower, (M, 2) m/s^2, from the state at the evaluation time.

    Parameters
    ----------
    x : ndarray, shape (N, 20)
        State (agents, observers, integrals), layout of :mod:`ti_encircle.problem.build`.
    co : Coefficients
        The problem's coefficients (:class:`ti_encircle.backends.numpy.stages.Coefficients`): r, the leader's k1..k3, the
        leader's offset and the followers' rotations R_i.

    Returns
    -------
    ndarray, shape (M, 2)
    """
    d = x[1:, PSI:PSI + 6] - x[1:, PHI:PHI + 6]  # (p^ - phi_p, v^ - phi_v, a^ - phi_a), (M, 6)
    ep = d[:, 0:2] - co.leader_offset6[0:2]
    ev = d[:, 2:4]
    ea = d[:, 4:6]
    w = co.k3[0, 0] * ea + co.k2[0, 0] * ev + co.k1[0, 0] * ep
    u0 = ea - w / co.r
    c, s = co.cos6[:, 0:1], co.sin6[:, 1:2]  # cos(2 pi i / N), sin(2 pi i / N)
    return np.column_stack([c[:, 0] * u0[:, 0] - s[:, 0] * u0[:, 1],
                            s[:, 0] * u0[:, 0] + c[:, 0] * u0[:, 1]])


class Stage:
    """The leader feed-forward of one problem (B = 1): the fold ``feedforward``."""

    def __init__(self, problem):
        pass

    def feedforward(self, co, x: np.ndarray, t: float, u: np.ndarray) -> np.ndarray:
        """(21) of every follower plus ``R_i u^_0`` (:func:`leader_feedforward`, with the slots
        of ``co`` at the evaluation), the leader's unchanged; ``u`` (N, 2) updated in place."""
        u[1:] = u[1:] + leader_feedforward(x, co)
        return u
