"""The proximity grid as top-level parallel passes: the per-step launch's way (issue #11).

Launch style (b) of :mod:`.proximity`: one kernel, :func:`kernel_proximity_step`, whose
top-level loops are the passes, each over blocks of ``prm[P_BLOCK]`` agents or buckets (one task
per block, so that both cores work; the engine's runtime hands out ``block_dim`` = 1 iteration
per task):

1. assign (over agents): agent i's bucket and its rank in the bucket (an atomic increment of
   ``counts``);
2. prefix (serial per member): ``start`` from ``counts``, which it zeroes again;
3. scatter (over agents): ``order[s] = i`` at slot s = start + rank (no atomic), and agent i's
   position and velocity copied to ``spos[b, s]``, so that the query reads a contiguous copy in
   bucket order (32 bytes a slot) instead of the state's scattered 160-byte rows;
4. sort (over buckets): each bucket by agent index, its ``spos`` rows moved along, so that the
   grid equals the serial build's whatever order the atomics took (the styles agree bit for bit);
5. query (over slots): :func:`.proximity.func_query_slot`; the push is written by agent, the
   closest candidate by slot, and each block merges its minimum and collision count atomically;
6. tie-break (over slots): the smallest key i (N + 1) + j among the slots at the minimum;
7. per member: ``out`` written and, where ``merge`` is 1, merged into the run statistics as
   outer step k (:func:`func_proximity_merge`; no separate launch).

``counts`` is all zero between calls (the prefix pass zeroes it, and so does the serial build),
so no pass zeroes it on entry. Measured at 10^5 agents against the earlier passes (a zeroing
pass, an atomic scatter cursor, the query reading the state by agent, a separate merge launch):
docs/collisions.md, "Cost".

Importing this module defines the kernel but compiles nothing and does not call ``ti.init``.
"""

import taichi as ti

from .layout import ST_PX_FIRST, ST_PX_I, ST_PX_J, ST_PX_K, ST_PX_MAX, ST_PX_MIN_D, ST_PX_STEPS
from .proximity import (
    KEY_NONE, NO_PAIR, O_MIN_D, O_MIN_I, O_MIN_J, O_N_COLL, P_BLOCK, P_DAMP, f64_1, f64_2, f64_3,
    func_cell, func_grid_prefix_member, func_hash, func_query_slot, i32_2, i64_1, pos_3, tgt_2,
)

__all__ = ["kernel_proximity_step", "func_grid_assign", "func_grid_scatter",
           "func_grid_sort_bucket", "func_proximity_merge"]


@ti.func
def func_grid_assign(pos: ti.template(), prm: ti.template(), bucket: ti.template(),
                     rank: ti.template(), counts: ti.template(), b, i):
    """Pass 1 (parallel over agents, ``counts`` zero): agent i's bucket and its rank (atomic)."""
    cx, cy = func_cell(pos, b, i, prm)
    c = func_hash(cx, cy, prm)
    bucket[b, i] = c
    rank[b, i] = ti.atomic_add(counts[b, c], 1)


@ti.func
def func_grid_scatter(pos: ti.template(), prm: ti.template(), bucket: ti.template(),
                      rank: ti.template(), start: ti.template(), order: ti.template(),
                      spos: ti.template(), b, i):
    """Pass 3 (parallel over agents): agent i into its slot s, its position (and, with damping,
    velocity: columns 2, 3) copied to ``spos[b, s]`` as float64."""
    s = start[b, bucket[b, i]] + rank[b, i]
    order[b, s] = i
    spos[b, s, 0] = ti.cast(pos[b, i, 0], ti.f64)
    spos[b, s, 1] = ti.cast(pos[b, i, 1], ti.f64)
    if prm[P_DAMP] > 0.0:  # read only with damping (``pos`` may have 2 columns)
        spos[b, s, 2] = ti.cast(pos[b, i, 2], ti.f64)
        spos[b, s, 3] = ti.cast(pos[b, i, 3], ti.f64)


@ti.func
def func_grid_sort_bucket(start: ti.template(), order: ti.template(), spos: ti.template(), b, t):
    """Pass 4 (parallel over buckets): insertion sort of bucket t by agent index, its ``spos``
    rows moved along, so that the grid equals the serial build's whatever the atomic ranks."""
    lo = start[b, t]
    for s in range(lo + 1, start[b, t + 1]):
        v = order[b, s]
        row = ti.Vector([spos[b, s, 0], spos[b, s, 1], spos[b, s, 2], spos[b, s, 3]])
        q = s - 1
        while q >= lo and order[b, q] > v:
            order[b, q + 1] = order[b, q]
            for c in ti.static(range(4)):
                spos[b, q + 1, c] = spos[b, q, c]
            q -= 1
        order[b, q + 1] = v
        for c in ti.static(range(4)):
            spos[b, q + 1, c] = row[c]


@ti.func
def func_proximity_merge(out: ti.template(), stats: ti.template(), b, k):
    """Merge member b's query of outer step k (``out[b]``) into its run statistics: the closest
    pair (strictly closer replaces, so the first step keeps a tie), steps with a collision, the
    most colliding pairs, the first step with one."""
    d = out[b, O_MIN_D]
    if d < stats[b, ST_PX_MIN_D]:
        stats[b, ST_PX_MIN_D] = d
        stats[b, ST_PX_I] = out[b, O_MIN_I]
        stats[b, ST_PX_J] = out[b, O_MIN_J]
        stats[b, ST_PX_K] = ti.cast(k, ti.f64)
    nc = out[b, O_N_COLL]
    if nc > 0.0:
        stats[b, ST_PX_STEPS] += 1.0
        stats[b, ST_PX_MAX] = ti.max(stats[b, ST_PX_MAX], nc)
        if stats[b, ST_PX_FIRST] < 0.0:
            stats[b, ST_PX_FIRST] = ti.cast(k, ti.f64)


@ti.kernel
def kernel_proximity_step(pos: pos_3, target: tgt_2, prm: f64_1, bucket: i32_2, rank: i32_2,
                          counts: i32_2, start: i32_2, order: i32_2, spos: f64_3,
                          near_d2: f64_2, near_j: i32_2, acc: f64_3, out: f64_2, keys: i64_1,
                          stats: f64_2, k: ti.i64, merge: ti.i32):
    """Style (b): the grid and its query as top-level parallel passes (module docstring).

    ``counts`` must be all zero on entry (it is again on exit). Writes ``acc`` (the push, m/s^2)
    and ``out`` (``O_*``); where ``merge`` is 1, merges ``out`` into ``stats`` as outer step k.
    """
    n = pos.shape[1]
    n_b = pos.shape[0]
    t_size = counts.shape[1]
    block = ti.cast(prm[P_BLOCK], ti.i32)
    n_blocks = (n + block - 1) // block
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_b, n_blocks):
        if blk == 0:
            out[b, O_MIN_D] = ti.math.inf
            out[b, O_N_COLL] = 0.0
            keys[b] = ti.i64(KEY_NONE)
        for i in range(blk * block, ti.min(n, (blk + 1) * block)):
            func_grid_assign(pos, prm, bucket, rank, counts, b, i)
    ti.loop_config(block_dim=1)
    for b in range(n_b):
        func_grid_prefix_member(counts, start, b)
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_b, n_blocks):
        for i in range(blk * block, ti.min(n, (blk + 1) * block)):
            func_grid_scatter(pos, prm, bucket, rank, start, order, spos, b, i)
    t_blocks = (t_size + block - 1) // block
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_b, t_blocks):
        for t in range(blk * block, ti.min(t_size, (blk + 1) * block)):
            func_grid_sort_bucket(start, order, spos, b, t)
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_b, n_blocks):
        low = ti.math.inf
        total = 0
        x0 = ti.cast(pos[b, 0, 0], ti.f64)  # the leader: cells are relative to it
        y0 = ti.cast(pos[b, 0, 1], ti.f64)
        for s in range(blk * block, ti.min(n, (blk + 1) * block)):
            d2, j, nc, ax, ay = func_query_slot(spos, target, prm, start, order, b, s, x0, y0)
            i = order[b, s]
            near_d2[b, s] = d2
            near_j[b, s] = j
            acc[b, i, 0] = ax
            acc[b, i, 1] = ay
            low = ti.min(low, d2)
            total += nc
        ti.atomic_min(out[b, O_MIN_D], low)
        ti.atomic_add(out[b, O_N_COLL], ti.cast(total, ti.f64))
    ti.loop_config(block_dim=1)
    for b, blk in ti.ndrange(n_b, n_blocks):
        best = out[b, O_MIN_D]
        if best < ti.math.inf:
            key = ti.i64(KEY_NONE)
            for s in range(blk * block, ti.min(n, (blk + 1) * block)):
                if near_d2[b, s] == best:
                    key = ti.min(key, ti.cast(order[b, s], ti.i64) * (n + 1) + near_j[b, s])
            ti.atomic_min(keys[b], key)
    for b in range(n_b):
        key = keys[b]
        if key < ti.i64(KEY_NONE):
            out[b, O_MIN_I] = ti.cast(key // (n + 1), ti.f64)
            out[b, O_MIN_J] = ti.cast(key % (n + 1), ti.f64)
        else:
            out[b, O_MIN_I] = ti.cast(NO_PAIR, ti.f64)
            out[b, O_MIN_J] = ti.cast(NO_PAIR, ti.f64)
        out[b, O_MIN_D] = ti.sqrt(out[b, O_MIN_D])
        if merge == 1:
            func_proximity_merge(out, stats, b, k)
