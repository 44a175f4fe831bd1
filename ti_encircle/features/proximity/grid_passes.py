"""The proximity grid and its lists as top-level parallel passes: the per-step launch's way (issue #11).

One kernel, :func:`kernel_proximity_step`, whose top-level loops are the passes, each over blocks
of ``prm[PRM.block]`` agents or buckets (one task per block, so that both cores work; the engine's
runtime hands out ``block_dim`` = 1 iteration per task). A step between builds (most steps: see
:mod:`.grid`) runs three streaming passes in agent order:

1. check (over agents): whether any agent has moved more than k / 2 from its reference position
   (:func:`.grid_query.func_moved_beyond_skin`); then, only for a member that must rebuild:

   a. assign (over agents): agent i's bucket, its rank in the bucket (an atomic increment of
      ``counts``) and its reference position;
   b. prefix (serial per member): ``start`` from ``counts``, which it zeroes again;
   c. scatter (over agents): ``order[s] = i`` at slot s = start + rank (no atomic), and agent
      i's position copied to ``spos[b, s, 0:2]`` (the per-step launch does not use these columns
      otherwise), so that the lists are built from positions in bucket order;
   d. sort (over buckets): each bucket by agent index (the copy moved along), so that the 3 x 3
      merge of :func:`.grid_query.func_scan_cells` visits agents in increasing index;
   e. count (over slots) and a prefix over agents: where each list starts in ``lists``; where
      the lists need more than its C entries, the member is left without lists
      (``out[b, OUT.valid]`` = :data:`~.grid.NO_LISTS`, the entries needed in ``OUT.need``;
      the host grows ``lists`` after the launch, :meth:`.taichi.ProximityBuffers.grow_lists`);
   f. fill (over slots): each agent's list in increasing index;

2. query (over agents): :func:`.grid_query.func_query_list` (or, for a member without lists,
   :func:`.grid_query.func_scan_cells` over its cells: the same numbers); the push and the
   closest candidate are written by agent, and each block merges its minimum and collision count
   atomically;
3. tie-break (over agents): the smallest key i (N + 1) + j among the agents at the minimum;

and per member: ``out`` written and, where ``merge`` is 1, merged into the run statistics as
outer step k (:func:`func_proximity_merge`).

``counts`` is all zero between calls (the prefix pass zeroes it, and so does the serial build).

Importing this module defines the kernel but compiles nothing and does not call ``ti.init``.
"""

import numpy as np
import taichi as ti

from ...backends.taichi.cfg_setting import cfg_optimization
from ...backends.taichi.layout import STATS
from .grid import (KEY_NONE, NO_LISTS, NO_PAIR, OUT, PRM, SPOS, f64_1, f64_2, f64_3, func_cell,
                   func_grid_prefix_member, func_hash, grow_lists, i32_2, i64_1, pos_3, tgt_2)
from .grid_query import func_list_agent, func_moved_beyond_skin, func_query_list, func_scan_cells

__all__ = ["kernel_proximity_step", "launch_proximity_step", "func_grid_assign", "func_grid_sort_bucket",
           "func_proximity_merge"]


@ti.func
def func_grid_assign(pos: ti.template(), prm: ti.template(), bucket: ti.template(),
                     rank: ti.template(), counts: ti.template(), ref: ti.template(), b, i):
    """Pass a (parallel over agents, ``counts`` zero): agent i's bucket, its rank (atomic) and its
    reference position."""
    cx, cy = func_cell(pos, b, i, prm)
    c = func_hash(cx, cy, prm)
    bucket[b, i] = c
    rank[b, i] = ti.atomic_add(counts[b, c], 1)
    ref[b, i, SPOS.ref_x] = ti.cast(pos[b, i, 0], ti.f64)
    ref[b, i, SPOS.ref_y] = ti.cast(pos[b, i, 1], ti.f64)


@ti.func
def func_grid_sort_bucket(start: ti.template(), order: ti.template(), spos: ti.template(), b, t):
    """Pass d (parallel over buckets): insertion sort of bucket t by agent index, the positions'
    copy by slot (``spos`` columns 0, 1) moved along."""
    lo = start[b, t]
    for s in range(lo + 1, start[b, t + 1]):
        v = order[b, s]
        x = spos[b, s, 0]
        y = spos[b, s, 1]
        q = s - 1
        while q >= lo and order[b, q] > v:
            order[b, q + 1] = order[b, q]
            spos[b, q + 1, 0] = spos[b, q, 0]
            spos[b, q + 1, 1] = spos[b, q, 1]
            q -= 1
        order[b, q + 1] = v
        spos[b, q + 1, 0] = x
        spos[b, q + 1, 1] = y


@ti.func
def func_proximity_merge(out: ti.template(), stats: ti.template(), b, k):
    """Merge member b's query of outer step k (``out[b]``) into its run statistics: the closest
    pair (strictly closer replaces, so the first step keeps a tie), steps with a collision, the
    most colliding pairs, the first step with one."""
    d = out[b, OUT.min_d]
    if d < stats[b, STATS.px_min_d]:
        stats[b, STATS.px_min_d] = d
        stats[b, STATS.px_i] = out[b, OUT.min_i]
        stats[b, STATS.px_j] = out[b, OUT.min_j]
        stats[b, STATS.px_k] = ti.cast(k, ti.f64)
    nc = out[b, OUT.n_coll]
    if nc > 0.0:
        stats[b, STATS.px_steps] += 1.0
        stats[b, STATS.px_max] = ti.max(stats[b, STATS.px_max], nc)
        if stats[b, STATS.px_first] < 0.0:
            stats[b, STATS.px_first] = ti.cast(k, ti.f64)


@ti.func
def func_query_block(pos: ti.template(), target: ti.template(), prm: ti.template(),
                     start: ti.template(), order: ti.template(), spos: ti.template(),
                     lists: ti.template(), near_d2: ti.template(), near_j: ti.template(),
                     acc: ti.template(), out: ti.template(), b, lo, hi, cells: ti.template()):
    """Query agents lo..hi-1 of member b from their lists (or, where ``cells``, the agents of
    slots lo..hi-1 over their cells), merging the block's minimum and collision count into
    ``out[b]``; returns 1 where one of them has moved beyond the skin since the build."""
    low = ti.math.inf
    total = 0
    moved = 0
    for s in range(lo, hi):
        i = s
        if ti.static(cells):
            i = order[b, s]  # slot order: the cells' buckets are read in sequence
        moved |= func_moved_beyond_skin(pos, spos, prm, b, i)
        d2 = ti.math.inf
        j = NO_PAIR
        nc = 0
        ax = 0.0
        ay = 0.0
        if ti.static(cells):
            d2, j, nc, ax, ay = func_scan_cells(pos, target, prm, start, order, spos, b, i)
        else:
            d2, j, nc, ax, ay = func_query_list(pos, target, prm, lists, b, i)
        near_d2[b, i] = d2
        near_j[b, i] = j
        acc[b, i, 0] = ax
        acc[b, i, 1] = ay
        low = ti.min(low, d2)
        total += nc
    ti.atomic_min(out[b, OUT.min_d], low)
    ti.atomic_add(out[b, OUT.n_coll], ti.cast(total, ti.f64))
    return moved


@ti.kernel
def kernel_proximity_step(pos: pos_3, target: tgt_2, prm: f64_1, bucket: i32_2, rank: i32_2,
                          counts: i32_2, start: i32_2, order: i32_2, spos: f64_3, lists: i32_2,
                          near_d2: f64_2, near_j: i32_2, acc: f64_3, out: f64_2, keys: i64_1,
                          stats: f64_2, k: ti.i64, merge: ti.i32):
    """The grid, its lists and their query as top-level parallel passes (module docstring).

    ``spos`` holds the reference positions (``SPOS.ref_x``, ``ref_y``); ``out`` must be all zero
    before a run's first launch; ``counts`` must be all zero on entry (it is again on exit).
    Writes ``acc`` (the push, m/s^2) and ``out`` (:data:`~.grid.OUT`); where ``merge`` is 1,
    merges ``out`` into ``stats`` as outer step k. ``keys`` has B + 1 entries (the last: whether any member rebuilds).
    """
    n = pos.shape[1]
    n_b = pos.shape[0]
    t_size = counts.shape[1]
    block = ti.cast(prm[PRM.block], ti.i32)
    n_blocks = (n + block - 1) // block
    keys[n_b] = 0  # 1 where any member rebuilds or has no lists (else passes a-f, 2 run no iteration)
    for b in range(n_b):
        out[b, OUT.min_d] = ti.math.inf
        out[b, OUT.n_coll] = 0.0
        keys[b] = ti.i64(KEY_NONE)
        out[b, OUT.rebuild] = ti.select(out[b, OUT.valid] > 0.0, 0.0, 1.0)
        if out[b, OUT.valid] != 1.0:  # pass 2 runs (the build's passes only where OUT.rebuild)
            keys[n_b] = 1
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_b, n_blocks):  # 1: query, and check that the build holds
        lo = blk * block
        hi = ti.min(n, (blk + 1) * block)
        moved = 0
        if out[b, OUT.valid] == 1.0:
            moved = func_query_block(pos, target, prm, start, order, spos, lists, near_d2,
                                     near_j, acc, out, b, lo, hi, False)
        elif out[b, OUT.valid] == NO_LISTS:  # queried over the cells in pass 2
            for i in range(lo, hi):
                moved |= func_moved_beyond_skin(pos, spos, prm, b, i)
        if moved == 1:
            out[b, OUT.rebuild] = 1.0
            keys[n_b] = 1
    n_r = ti.cast(keys[n_b], ti.i32) * n_b  # members passes a-f and 2 run over (0 or all)
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_r, n_blocks):  # a
        if out[b, OUT.rebuild] > 0.0:
            for i in range(blk * block, ti.min(n, (blk + 1) * block)):
                func_grid_assign(pos, prm, bucket, rank, counts, spos, b, i)
    for b in range(n_r):  # b
        if out[b, OUT.rebuild] > 0.0:
            func_grid_prefix_member(counts, start, b)
            out[b, OUT.min_d] = ti.math.inf  # the query above is void: it is redone below
            out[b, OUT.n_coll] = 0.0
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_r, n_blocks):  # c
        if out[b, OUT.rebuild] > 0.0:
            for i in range(blk * block, ti.min(n, (blk + 1) * block)):
                slot = start[b, bucket[b, i]] + rank[b, i]
                order[b, slot] = i
                spos[b, slot, 0] = spos[b, i, SPOS.ref_x]  # the position, by slot
                spos[b, slot, 1] = spos[b, i, SPOS.ref_y]
    t_blocks = (t_size + block - 1) // block
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_r, t_blocks):  # d
        if out[b, OUT.rebuild] > 0.0:
            for t in range(blk * block, ti.min(t_size, (blk + 1) * block)):
                func_grid_sort_bucket(start, order, spos, b, t)
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_r, n_blocks):  # e: count, in slot order
        if out[b, OUT.rebuild] > 0.0:
            for s in range(blk * block, ti.min(n, (blk + 1) * block)):
                i = order[b, s]
                lists[b, i + 1] = func_list_agent(spos, prm, start, order, spos, lists, b, i, s,
                                                  0, 0, True)
    for b in range(n_r):  # e: where each list starts
        if out[b, OUT.rebuild] > 0.0:
            lists[b, 0] = n + 1
            for i in range(n):
                lists[b, i + 1] += lists[b, i]
            out[b, OUT.need] = ti.cast(lists[b, n] - (n + 1), ti.f64)
            out[b, OUT.valid] = ti.select(lists[b, n] <= lists.shape[1], 1.0, NO_LISTS)
            out[b, OUT.builds] += 1.0
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_r, n_blocks):  # f: fill, in slot order
        if out[b, OUT.rebuild] > 0.0 and out[b, OUT.valid] == 1.0:
            for s in range(blk * block, ti.min(n, (blk + 1) * block)):
                i = order[b, s]
                func_list_agent(spos, prm, start, order, spos, lists, b, i, s, lists[b, i], 1,
                                True)
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_r, n_blocks):  # 2: the query of a member just rebuilt
        lo = blk * block
        hi = ti.min(n, (blk + 1) * block)
        if out[b, OUT.rebuild] > 0.0 and out[b, OUT.valid] == 1.0:
            func_query_block(pos, target, prm, start, order, spos, lists, near_d2, near_j, acc,
                             out, b, lo, hi, False)
        elif out[b, OUT.valid] == NO_LISTS:  # no lists: over the cells (the one call site)
            func_query_block(pos, target, prm, start, order, spos, lists, near_d2, near_j, acc,
                             out, b, lo, hi, True)
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_b, n_blocks):  # 3: tie-break
        best = out[b, OUT.min_d]
        if best < ti.math.inf:
            key = ti.i64(KEY_NONE)
            for i in range(blk * block, ti.min(n, (blk + 1) * block)):
                if near_d2[b, i] == best:
                    key = ti.min(key, ti.cast(i, ti.i64) * (n + 1) + near_j[b, i])
            ti.atomic_min(keys[b], key)
    for b in range(n_b):
        key = keys[b]
        if key < ti.i64(KEY_NONE):
            out[b, OUT.min_i] = ti.cast(key // (n + 1), ti.f64)
            out[b, OUT.min_j] = ti.cast(key % (n + 1), ti.f64)
        else:
            out[b, OUT.min_i] = ti.cast(NO_PAIR, ti.f64)
            out[b, OUT.min_j] = ti.cast(NO_PAIR, ti.f64)
        out[b, OUT.min_d] = ti.sqrt(out[b, OUT.min_d])
        if merge == 1:
            func_proximity_merge(out, stats, b, k)


def launch_proximity_step(pos, target, prm, ws: dict, stats=None, k: int = 0,
                          merge: bool = False) -> bool:
    """:func:`kernel_proximity_step` on the workspace ``ws`` (:func:`.grid.allocate_workspace`
    with :func:`.grid.allocate_lists`), compiled (on its first launch) with Taichi's
    control-flow-graph optimisation whatever the step kernels' settings
    (:mod:`ti_encircle.backends.taichi.cfg_setting`); then :func:`.grid.grow_lists`, whose result it returns.
    ``stats`` (B, STATS.width) receives the step where ``merge`` (else it may be None)."""
    if stats is None:
        stats = np.zeros((1, 1))
    with cfg_optimization(True):
        kernel_proximity_step(pos, target, prm, ws["bucket"], ws["rank"], ws["counts"],
                              ws["start"], ws["order"], ws["spos"], ws["lists"], ws["near_d2"],
                              ws["near_j"], ws["acc"], ws["out"], ws["keys"], stats, k,
                              1 if merge else 0)
    return grow_lists(ws)
