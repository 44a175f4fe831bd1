"""The proximity feature's Taichi stage: the grid inside the fused kernels, the push in (21).

Its pack holds the grid's parameters and work arrays (:class:`~ti_encircle.backends.taichi.
collisions.ProximityBuffers`) and ``px_avoid`` (0: distances only; 1: the push enters (21); 2: and
the integral of (20) is held while an agent is pushed). The per-step launch's pack holds the push
and the flag only: there the grid runs in its own parallel passes, before each pass of the step
(host hooks). Importing this module compiles nothing.
"""

import numpy as np

from .taichi import ProximityBuffers, func_copy_positions, func_member_proximity
from ...backends.taichi.layout import f64_1, f64_2, f64_3, ti
from .grid import OUT, i32_2
from ...backends.taichi.stage import TaichiStage

__all__ = ["Stage"]


@ti.func
def func_proximity_substep_start(pk: ti.template(), state: ti.template(), target: ti.template(),
                                 stats: ti.template(), b, k, first, measured):
    """The proximity of the state at t_k (once, merged as step k; a redo keeps it) and, with
    avoidance, the push of each later sub-step's state. Positions are copied out so that the
    grid has one call site (compile time)."""
    if measured == 0 or (first == 0 and pk.px_avoid > 0.0):
        func_copy_positions(state, target, pk.px_pos, pk.px_tgt, b)
        func_member_proximity(pk.px_pos, pk.px_tgt, pk.px_prm, pk.px_bucket, pk.px_counts,
                              pk.px_start, pk.px_order, pk.px_lists, pk.px_pos, pk.px_acc,
                              pk.px_out, stats, b, k, 1 - measured)
        measured = 1
    return measured


@ti.func
def func_proximity_implicit_step_start(pk: ti.template(), state: ti.template(),
                                       target: ti.template(),
                                       stats: ti.template(), b, k):
    """The proximity (and the push) of the state at t_k, merged as step k."""
    func_member_proximity(state, target, pk.px_prm, pk.px_bucket, pk.px_counts, pk.px_start,
                          pk.px_order, pk.px_lists, pk.px_pos, pk.px_acc, pk.px_out, stats,
                          b, k, 1)


@ti.func
def func_proximity_control(pk: ti.template(), b, i, c: ti.template(), u):
    """(21) plus the push (docs/collisions.md), m/s^2."""
    if pk.px_avoid > 0.0:
        u += pk.px_acc[b, i, c]
    return u


@ti.func
def func_proximity_integral_rate(pk: ti.template(), b, i, rate):
    """The rate of the integral of (20): held at 0 while agent i is pushed
    (``safety.hold_integral``), so that it does not wind up against the push."""
    if pk.px_avoid > 1.5:
        if pk.px_acc[b, i, 0] != 0.0 or pk.px_acc[b, i, 1] != 0.0:
            rate = 0.0
    return rate


@ti.func
def func_proximity_record(pk: ti.template(), src: ti.template(), tsrc: ti.template(), b, j, i):
    """Record j of the collisions over time (docs/collisions.md, "Collisions over time"): the
    closest pair's distance (m; inf where no pair is within the search radius) and the pairs
    closer than two vehicle radii of the state at t_k, which ``px_out[b]`` holds at the first
    (sub-)step of step k; written once, by follower 1."""
    if i == 1:
        pk.px_rec[b, j, 0] = pk.px_out[b, OUT.min_d]
        pk.px_rec[b, j, 1] = pk.px_out[b, OUT.n_coll]


class Stage(TaichiStage):
    name = "proximity"
    _FUSED = dict(px_prm=f64_1, px_bucket=i32_2, px_counts=i32_2, px_start=i32_2,
                  px_order=i32_2, px_lists=i32_2, px_acc=f64_3, px_out=f64_2, px_pos=f64_3,
                  px_tgt=f64_2, px_avoid=ti.f64, px_rec=f64_3)
    # the lists and their validity also serve the safety filter's neighbours (.cbf_hooks)
    _PER_STEP = dict(px_acc=f64_3, px_avoid=ti.f64, px_lists=i32_2, px_out=f64_2, px_rec=f64_3)

    @classmethod
    def members(cls, launch: str) -> dict:
        return cls._PER_STEP if launch == "per_step" else cls._FUSED

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        self.prox = ProximityBuffers(pb)
        self.prox.reset_stats(buf.stats)
        #: (B, R, 2): per record, the closest pair's distance (m) and the colliding pairs
        self.rec = np.full((pb.batch, len(pb.record_steps), 2), np.nan)

    def values(self) -> dict:
        p = self.prox
        avoid = p.avoid_flag()
        if self.launch == "per_step":
            return dict(px_acc=p.ws["acc"], px_avoid=avoid, px_lists=p.ws["lists"],
                        px_out=p.ws["out"], px_rec=self.rec)
        names = [m for m in self._FUSED if m not in ("px_avoid", "px_rec")]
        return dict(zip(names, p.args()), px_avoid=avoid, px_rec=self.rec)

    # -- host hooks ------------------------------------------------------------------------------
    def after_chunk(self, buf) -> bool:
        return self.prox.grow_lists()  # a crowd outgrew the neighbour lists

    def before_step(self, k, buf, which, src, tsrc) -> bool:
        self.prox.per_step(src, tsrc, buf.stats, k, merge=True)  # the state at t_k, as step k
        return False

    def before_substep(self, buf, src, tsrc) -> None:
        if self.prox.avoid:  # the push of a later sub-step's state
            self.prox.per_step(src, tsrc, buf.stats, 0, merge=False)

    def raw_fields(self, buf) -> dict:
        return {"collisions": self.prox.collision_stats(buf.stats),
                "min_distance": self.rec[:, :, 0].copy(),
                "colliding_pairs": self.rec[:, :, 1].astype(np.int64)}

    # device hooks: module-level ti.funcs (Taichi takes a ti.func defined in a class body
    # for a method)
    substep_start = func_proximity_substep_start
    implicit_step_start = func_proximity_implicit_step_start
    control = func_proximity_control
    integral_rate = func_proximity_integral_rate
    record = func_proximity_record
