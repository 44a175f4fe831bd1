"""The target input's NumPy stage: the maneuvering target (docs/maneuver.md).

Written independently of the Taichi kernels (:mod:`.taichi`): the forced target advanced over each
(sub-)step by the model's exact step :func:`.step.advance_target` (model mathematics, as
:mod:`ti_encircle.core.theory` is, not step code; the kernels have their own ``ti.func``), in
place of the core's Euler step of (2) without input. The rotating slots are the rotation
feature's (:mod:`ti_encircle.features.rotation.numpy`).
"""

from __future__ import annotations

import numpy as np

from .model import InputEncoding
from .step import advance_target
from ...problem.build import Problem

__all__ = ["Stage"]


class Stage:
    """The target's input u_T(t) of one problem (B = 1): the fold ``target_step``.

    Parameters
    ----------
    problem : Problem
        With a target input (``problem.input_kind != 0``).
    """

    def __init__(self, problem: Problem):
        self.r = float(problem.r)
        self.enc = InputEncoding(int(problem.input_kind), np.asarray(problem.input_coef),
                                 np.asarray(problem.input_knots))

    def advance_target(self, target: np.ndarray, t: float, h: float) -> np.ndarray:
        """The forced target's state (6,) at ``t + h``: the exact step of
        :func:`.step.advance_target` (model mathematics)."""
        return advance_target(self.enc, self.r, target, float(t), float(h))

    def target_step(self, target: np.ndarray, t: float, h: float, euler: np.ndarray) -> np.ndarray:
        """(2) with input over the (sub-)step from t to t + h, exactly, in place of the core's
        Euler step ``euler`` (6,)."""
        return self.advance_target(target, t, h)
