"""The rotation's Taichi stage: errors (18) against the turning slot and the feed-forward of (21).

Its pack holds the maneuver array (omega at ``MAN.omega``;
:mod:`ti_encircle.features.target_input.taichi`).
Importing this module compiles nothing.
"""

from ...backends.taichi.layout import f64_1, ti
from ..target_input.taichi import (func_feedforward, func_leader_errors_rotating,
                                   func_slot_reference, maneuver_array)
from ...backends.taichi.stage import TaichiStage

__all__ = ["Stage"]


@ti.func
def func_rotation_leader_errors(pk: ti.template(), src: ti.template(), target: ti.template(),
                                leader_offset: ti.template(), b, t):
    """(18) against the leader's rotating slot at t."""
    return func_leader_errors_rotating(src, target, leader_offset, pk.rot_man, b, t)


@ti.func
def func_rotation_feedforward(pk: ti.template(), src: ti.template(), params: ti.template(),
                              leader_offset: ti.template(), r, b, i, t):
    """The rotation's feed-forward of agent i in (21), m/s^2."""
    return func_feedforward(src, params, leader_offset, pk.rot_man, r, b, i, t)


@ti.func
def func_rotation_leader_implicit(pk: ti.template(), src: ti.template(), tsrc: ti.template(),
                                  tdst: ti.template(), params: ti.template(),
                                  leader_offset: ti.template(),
                                  r, b, t, h):
    """The implicit leader step's (errors (18) at t, what e_a+ subtracts from a+ (the
    target's new acceleration and the slot's d''(t + h)), feed-forward)."""
    e = func_leader_errors_rotating(src, tsrc, leader_offset, pk.rot_man, b, t)
    d_next = func_slot_reference(leader_offset, pk.rot_man, b, t + h)
    off0 = ti.Vector([tdst[b, 4] + d_next[4], tdst[b, 5] + d_next[5]])
    ff = func_feedforward(src, params, leader_offset, pk.rot_man, r, b, 0, t)
    return e, off0, ff


class Stage(TaichiStage):
    name = "rotation"

    @classmethod
    def members(cls, launch: str) -> dict:
        return dict(rot_man=f64_1)

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        self.man = maneuver_array(pb)

    def values(self) -> dict:
        return dict(rot_man=self.man)

    # device hooks: module-level ti.funcs (Taichi takes a ti.func defined in a class body
    # for a method)
    leader_errors = func_rotation_leader_errors
    feedforward = func_rotation_feedforward
    leader_implicit = func_rotation_leader_implicit
