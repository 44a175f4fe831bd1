"""The target input's Taichi stage: the target's exact step under u_T (docs/maneuver.md).

Its pack holds the maneuver array (:func:`~ti_encircle.features.target_input.taichi.maneuver_array`:
the input's kind, coefficients and knots). Importing this module compiles nothing.
"""

from ...backends.taichi.layout import f64_1, ti
from .taichi import func_target_exact, maneuver_array
from ...backends.taichi.stage import TaichiStage

__all__ = ["Stage"]


@ti.func
def func_target_input_target_step(pk: ti.template(), tsrc: ti.template(), tdst: ti.template(),
                                  r, b, h, t):
    """(2) with input, exactly, over the (sub-)step from t to t + h (over the Euler step)."""
    func_target_exact(tsrc, tdst, pk.tin_man, r, b, h, t)


class Stage(TaichiStage):
    name = "target_input"

    @classmethod
    def members(cls, launch: str) -> dict:
        return dict(tin_man=f64_1)

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        self.man = maneuver_array(pb)

    def values(self) -> dict:
        return dict(tin_man=self.man)

    # device hooks: module-level ti.funcs (Taichi takes a ti.func defined in a class body
    # for a method)
    target_step = func_target_input_target_step
