"""The NumPy reference's maneuvering target and rotating slots (docs/maneuver.md).

Written independently of the Taichi kernels (:mod:`.taichi`): the
rotation in complex form, the leader's offset ``z(t) = z0 e^(i omega t)`` with
``z0 = l e^(i theta0)`` and its derivatives ``(i omega)^k z``, follower i's slot turned by
``e^(2 pi i i / N)``; the forced target advanced by the model's exact step
:func:`.step.advance_target` (model mathematics, as
:mod:`ti_encircle.core.theory` is, not step code; the kernels have their own ``ti.func``). The schemes call these behind ``forced`` / ``rotating`` so that a run without
``target.input`` and with ``controller.omega = 0`` evaluates the paper's expressions unchanged.
"""

from __future__ import annotations

import numpy as np

from .model import KIND_NONE, InputEncoding
from .step import advance_target
from ...problem.build import COS, PHI, PSI, SIN, Problem


class ManeuverTerms:
    """The target's input and the rotation of one problem (B = 1).

    Attributes
    ----------
    forced : bool
        The target has an input (``problem.input_kind != 0``).
    rotating : bool
        ``problem.omega != 0``.
    """

    def __init__(self, problem: Problem):
        kind = int(getattr(problem, "input_kind", KIND_NONE))
        self.forced = kind != KIND_NONE
        self.omega = float(getattr(problem, "omega", 0.0))
        self.rotating = self.omega != 0.0
        self.r = float(problem.r)
        self.enc = InputEncoding(kind, np.asarray(getattr(problem, "input_coef", np.zeros(7))),
                                 np.asarray(getattr(problem, "input_knots", np.zeros((1, 3)))))
        off = np.asarray(problem.leader_offset[0], dtype=np.float64)
        self.z0 = complex(off[0], off[1])
        p = np.asarray(problem.params[0], dtype=np.float64)
        self.turn = p[1:, COS] + 1j * p[1:, SIN]  # e^(2 pi i i / N), (M,)

    def advance_target(self, target: np.ndarray, t: float, h: float) -> np.ndarray:
        """The forced target's state (6,) at ``t + h``: the exact step of
        :func:`.step.advance_target` (model mathematics)."""
        return advance_target(self.enc, self.r, target, float(t), float(h))

    def slot_reference(self, t: float) -> np.ndarray:
        """``(d, d', d'')`` of the leader's slot at t, (6,): ``(i omega)^k z0 e^(i omega t)``."""
        iw = 1j * self.omega
        z = self.z0 * np.exp(iw * t)
        levels = (z, iw * z, iw * iw * z)
        return np.array([c for q in levels for c in (q.real, q.imag)])

    def feedforward(self, x: np.ndarray, t: float) -> np.ndarray:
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
