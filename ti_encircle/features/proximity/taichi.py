"""Proximity and avoidance inside the engine's step (issue #11, docs/collisions.md).

The grid of :mod:`.grid` is queried for every member at the start of each outer step k (the
state at t_k) and, with avoidance on, again before every further sub-step, and rebuilt where it no
longer holds; its ``acc`` (B, N, 2), m/s^2, is the push added to the control (21) by the step
kernels, and its ``out`` (B, OUT.width) is merged into the run's statistics
(``stats[b, STATS.px_*]``) once per outer step by :func:`func_proximity_merge`. Two launch styles, as the grid's: inside the fused kernels
(:func:`func_member_proximity`, serial for member b) and, for the per-step launch,
:func:`.grid_passes.launch_proximity_step` (its last pass merges) before the step kernel.

:class:`ProximityBuffers` holds the parameters and work arrays of one run (placeholders of size 1
where the problem measures no proximity: the kernels then never touch them).

Importing this module defines the kernels but compiles nothing and does not call ``ti.init``.
"""


import math

import numpy as np
import taichi as ti

from ...backends.contract import CollisionStats
from ...backends.taichi.layout import STATS
from .grid import allocate_lists, allocate_workspace, grow_lists, pack_params
from .grid_query import func_proximity_member
from .grid_passes import func_proximity_merge, launch_proximity_step

__all__ = ["ProximityBuffers", "func_proximity_merge", "func_member_proximity",
           "func_copy_positions"]


class ProximityBuffers:
    """The proximity parameters and work arrays of one run (NumPy arrays, kernel arguments).

    Parameters
    ----------
    pb : Problem
        ``pb.proximity`` (a :class:`~.config.ProximitySpec`): the feature is on (its stage,
        :mod:`.hooks`, makes these only then).
    """

    def __init__(self, pb):
        spec = pb.proximity
        self.avoid = bool(spec.avoid)
        self.freeze = bool(self.avoid and spec.hold_integral)
        self.prm = pack_params(pb.n_agents, **spec.kwargs())
        self.ws = allocate_workspace(pb.batch, pb.n_agents)
        self.ws.update(allocate_lists(pb.batch, pb.n_agents))
        # the fused kernel's copy of positions and velocities (the damping term reads them),
        # by agent, and the reference positions of the grid's last build (columns 4, 5)
        self.pos = self.ws["spos"]
        self.tgt = np.zeros((pb.batch, 4))

    def args(self) -> tuple:
        """The step kernels' trailing arguments: prm, bucket, counts, start, order, lists, acc,
        out and the positions' copy (pos (B, N, 6): positions, m, velocities, m/s, and the grid's
        reference positions, m; target (B, 4): position and velocity)."""
        w = self.ws
        return (self.prm, w["bucket"], w["counts"], w["start"], w["order"], w["lists"], w["acc"],
                w["out"], self.pos, self.tgt)

    def avoid_flag(self) -> float:
        """0: distances only; 1: the push enters (21); 2: and the integral of (20) is held while
        an agent is pushed (the pack's ``px_avoid``)."""
        return (2.0 if self.freeze else 1.0) if self.avoid else 0.0

    @staticmethod
    def reset_stats(stats: np.ndarray) -> None:
        """The proximity statistics' starting values in ``stats`` (B, STATS.width)."""
        stats[:, STATS.px_min_d] = math.inf
        stats[:, [STATS.px_i, STATS.px_j, STATS.px_k, STATS.px_first]] = -1.0
        stats[:, [STATS.px_steps, STATS.px_max]] = 0.0

    def per_step(self, src, tsrc, stats, k: int, merge: bool) -> None:
        """The per-step launch's proximity of the state in ``src`` (all members, parallel passes);
        merged into ``stats`` as outer step k where ``merge``."""
        launch_proximity_step(src, tsrc, self.prm, self.ws, stats, k, merge)

    def grow_lists(self) -> bool:
        """:func:`.grid.grow_lists` of this run's workspace (True where it replaced the lists)."""
        return bool(grow_lists(self.ws))

    @staticmethod
    def collision_stats(stats: np.ndarray) -> CollisionStats:
        """The run's :class:`CollisionStats` from ``stats`` (B, STATS.width)."""
        i64 = lambda c: stats[:, c].astype(np.int64)  # noqa: E731
        return CollisionStats(
            collision_min_distance=stats[:, STATS.px_min_d].copy(),
            collision_pair_i=i64(STATS.px_i), collision_pair_j=i64(STATS.px_j),
            collision_min_step=i64(STATS.px_k), collision_steps=i64(STATS.px_steps),
            collision_max_pairs=i64(STATS.px_max), collision_first_step=i64(STATS.px_first))


@ti.func
def func_copy_positions(state: ti.template(), target: ti.template(), pos: ti.template(),
                        tgt: ti.template(), b):
    """Copy member b's positions and velocities (columns 0..3 of the state and the target) into
    ``pos``, ``tgt``."""
    for i in range(state.shape[1]):
        for c in ti.static(range(4)):
            pos[b, i, c] = ti.cast(state[b, i, c], ti.f64)
    for c in ti.static(range(4)):
        tgt[b, c] = ti.cast(target[b, c], ti.f64)


@ti.func
def func_member_proximity(pos: ti.template(), target: ti.template(), prm: ti.template(),
                          bucket: ti.template(), counts: ti.template(), start: ti.template(),
                          order: ti.template(), lists: ti.template(), ref: ti.template(),
                          acc: ti.template(), out: ti.template(), stats: ti.template(), b, k,
                          merge):
    """Member b's proximity, serially (fused kernels; the grid rebuilt where it no longer holds,
    :func:`.grid_query.func_proximity_member`): ``acc[b]`` (the push, m/s^2) and ``out[b]``;
    merged into ``stats[b]`` as outer step k where ``merge`` is 1. ``ref`` holds the reference
    positions (columns 4, 5)."""
    func_proximity_member(pos, target, prm, bucket, counts, start, order, ref, lists, acc, out, b)
    if merge == 1:
        func_proximity_merge(out, stats, b, k)
