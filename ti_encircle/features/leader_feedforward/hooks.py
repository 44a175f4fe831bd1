"""The leader feed-forward's Taichi stage: the followers' R_i u^_0 in (21) (issue 28).

It needs no arrays (its pack is empty, so the kernels take none). Importing this module compiles
nothing.
"""

from ...backends.taichi.layout import ti
from ...backends.taichi.stage import TaichiStage
from ...backends.taichi.stages import func_leader_feedforward

__all__ = ["Stage"]


@ti.func
def func_leader_feedforward_feedforward(pk: ti.template(), src: ti.template(),
                                        params: ti.template(),
                                        leader_offset: ti.template(), r, b, i, t):
    """R_i u^_0 from follower i's leader observer (zero for the leader), m/s^2."""
    f = ti.Vector.zero(ti.f64, 2)
    if i > 0:
        f = func_leader_feedforward(src, params, leader_offset, r, b, i)
    return f


class Stage(TaichiStage):
    name = "leader_feedforward"

    @classmethod
    def members(cls, launch: str) -> dict:
        return {}

    def values(self) -> dict:
        return {}

    # device hooks: module-level ti.funcs (Taichi takes a ti.func defined in a class body
    # for a method)
    feedforward = func_leader_feedforward_feedforward
