"""The proximity queries: one agent's candidates in increasing index (issue #11).

Agent i's step result (:mod:`.grid`, "A grid rebuilt only when it has to be") is summed over
its candidates j in increasing j, whichever way they are found:

* :func:`func_scan_cells` merges the build's 3 x 3 cells around agent i's reference position (each
  bucket holds its agents in increasing index: the serial scatter fills it in agent order, the
  per-step passes sort it), so it visits every agent of those buckets once, in increasing j: a
  member whose lists did not fit is queried this way;
* :func:`func_query_list` reads agent i's list (both launch styles, between builds), which
  :func:`func_list_agent` wrote in increasing j.

Both add each candidate's terms with :func:`func_candidate` and finish with :func:`func_finish`
(the target and the cap on the push), so the two give the same numbers bit for bit: the lists are
a subset of the cells' agents, and the agents they leave out are farther than d_s and the search
radius (their terms are exact zeros).

Importing this module defines the device functions but compiles nothing and does not call
``ti.init``.
"""

import taichi as ti

from .grid import (NO_LISTS, NO_PAIR, OUT, PRM, SPOS, func_cell_at, func_grid_build_member,
                   func_hash)
from .repulsion import func_pair_terms

__all__ = ["func_point", "func_candidate", "func_finish", "func_cell_ranges", "func_scan_cells",
           "func_list_agent", "func_query_list", "func_moved_beyond_skin",
           "func_build_lists_member", "func_proximity_member"]


@ti.func
def func_xy(pos: ti.template(), b, i):
    """Agent i's position (m), float64."""
    return ti.cast(pos[b, i, 0], ti.f64), ti.cast(pos[b, i, 1], ti.f64)


@ti.func
def func_velocity(pos: ti.template(), b, i, damp):
    """Agent i's velocity (columns 2, 3 of ``pos``, m/s), read only with damping (else zeros)."""
    vx = 0.0
    vy = 0.0
    if damp > 0.0:
        vx = ti.cast(pos[b, i, 2], ti.f64)
        vy = ti.cast(pos[b, i, 3], ti.f64)
    return vx, vy


@ti.func
def func_point(prm: ti.template(), i, xi, yi, vxi, vyi, j, xj, yj, vxj, vyj, best_d2_in,
               best_j_in, n_close_in, ax_in, ay_in):
    """Agent i (at xi, yi, velocity vxi, vyi) against point j > i or j < i (at xj, yj, velocity
    vxj, vyj), the next in increasing j: the running results (closest j > i within the search
    radius, collisions, the push), updated."""
    best_d2 = best_d2_in
    best_j = best_j_in
    n_close = n_close_in
    ax = ax_in
    ay = ay_in
    d2, fx, fy = func_pair_terms(xi, yi, xj, yj, vxi - vxj, vyi - vyj, i, j, prm[PRM.radius],
                                 prm[PRM.gain], prm[PRM.damping])
    ax += fx
    ay += fy
    if j > i and d2 <= prm[PRM.search2]:
        if d2 < best_d2:  # j increases: a tie keeps the smaller j
            best_d2 = d2
            best_j = j
        if d2 < prm[PRM.coll2]:
            n_close += 1
    return best_d2, best_j, n_close, ax, ay


@ti.func
def func_candidate(pos: ti.template(), prm: ti.template(), b, i, xi, yi, vxi, vyi, j,
                   best_d2, best_j, n_close, ax, ay):
    """:func:`func_point` of agent j != i (row j of ``pos``)."""
    xj, yj = func_xy(pos, b, j)
    vxj, vyj = func_velocity(pos, b, j, prm[PRM.damping])
    return func_point(prm, i, xi, yi, vxi, vyi, j, xj, yj, vxj, vyj, best_d2, best_j, n_close,
                      ax, ay)


@ti.func
def func_finish(target: ti.template(), prm: ti.template(), b, i, n, xi, yi, vxi, vyi, best_d2_in,
                best_j_in, n_close_in, ax_in, ay_in):
    """The target as obstacle N (where ``prm[PRM.target]``; N is larger than every agent's index)
    and the cap on the push's norm.

    Returns
    -------
    (best_d2, best_j, n_close, ax, ay)
        The smallest squared distance (m^2) to an agent j > i (or the target, j = N) within the
        search radius and that j (ties: the smallest j; ``inf``, -1 if none); the number of
        those j closer than the collision distance; agent i's summed repulsion (m/s^2) from every
        agent (and the target) closer than d_s, its norm capped at ``prm[PRM.max_accel]``.
    """
    best_d2 = best_d2_in
    best_j = best_j_in
    n_close = n_close_in
    ax = ax_in
    ay = ay_in
    if prm[PRM.target] > 0.0:
        vxt = 0.0
        vyt = 0.0
        if prm[PRM.damping] > 0.0:
            vxt = ti.cast(target[b, 2], ti.f64)
            vyt = ti.cast(target[b, 3], ti.f64)
        best_d2, best_j, n_close, ax, ay = func_point(
            prm, i, xi, yi, vxi, vyi, n, ti.cast(target[b, 0], ti.f64),
            ti.cast(target[b, 1], ti.f64), vxt, vyt, best_d2, best_j, n_close, ax, ay)
    norm2 = ax * ax + ay * ay
    cap = prm[PRM.max_accel]
    if norm2 > cap * cap:
        scale = cap / ti.sqrt(norm2)
        ax *= scale
        ay *= scale
    return best_d2, best_j, n_close, ax, ay


@ti.func
def func_cell_ranges(prm: ti.template(), start: ti.template(), ref: ti.template(), b, x, y):
    """The slots (lo, hi) of the build's 9 buckets of the 3 x 3 cells around the reference
    position (x, y) (m) of an agent, rows dy = -1, 0, 1, each left to right; a bucket that an
    earlier cell shares has an empty range (lo = hi), so that every agent of those buckets is in
    exactly one range."""
    cx, cy = func_cell_at(x, y, ref[b, 0, SPOS.ref_x], ref[b, 0, SPOS.ref_y], prm)
    buckets = ti.Vector([0] * 9, dt=ti.i32)
    lo = ti.Vector([0] * 9, dt=ti.i32)
    hi = ti.Vector([0] * 9, dt=ti.i32)
    for k in range(9):  # run-time loops, not unrolled: compile time (the same order)
        bk = func_hash(cx + (k % 3 - 1), cy + (k // 3 - 1), prm)
        buckets[k] = bk
        seen = 0
        for m in range(k):
            if buckets[m] == bk:
                seen = 1
        if seen == 0:
            lo[k] = start[b, bk]
            hi[k] = start[b, bk + 1]
    return lo, hi


@ti.func
def func_scan_cells(pos: ti.template(), target: ti.template(), prm: ti.template(),
                    start: ti.template(), order: ti.template(), ref: ti.template(), b, i):
    """Agent i's result (:func:`func_finish`) from every agent of the build's 3 x 3 cells around
    its reference position, in increasing index: a merge of the 9 buckets, each sorted."""
    n = order.shape[1]
    xi, yi = func_xy(pos, b, i)
    vxi, vyi = func_velocity(pos, b, i, prm[PRM.damping])
    lo, hi = func_cell_ranges(prm, start, ref, b, ref[b, i, SPOS.ref_x], ref[b, i, SPOS.ref_y])
    head = ti.Vector([0] * 9, dt=ti.i32)  # the agent at lo (n: the bucket is used up)
    for k in range(9):
        head[k] = n
        if lo[k] < hi[k]:
            head[k] = order[b, lo[k]]
    best_d2 = ti.math.inf
    best_j = NO_PAIR
    n_close = 0
    ax = 0.0
    ay = 0.0
    while True:
        j = n
        for k in range(9):
            j = ti.min(j, head[k])
        if j == n:
            break
        for k in range(9):
            if head[k] == j:  # one bucket holds j (the ranges are distinct)
                lo[k] += 1
                head[k] = n
                if lo[k] < hi[k]:
                    head[k] = order[b, lo[k]]
        if j != i:
            best_d2, best_j, n_close, ax, ay = func_candidate(pos, prm, b, i, xi, yi, vxi, vyi, j,
                                                              best_d2, best_j, n_close, ax, ay)
    return func_finish(target, prm, b, i, n, xi, yi, vxi, vyi, best_d2, best_j, n_close, ax, ay)


@ti.func
def func_list_agent(pos: ti.template(), prm: ti.template(), start: ti.template(),
                    order: ti.template(), ref: ti.template(), lists: ti.template(), b, i, r, w,
                    fill, by_slot: ti.template()):
    """The number of agents j != i of the build's 3 x 3 cells around agent i with
    ``d^2 <= prm[PRM.list2]``; where ``fill`` is 1, also written to ``lists[b, w:]`` in increasing j
    (gathered bucket by bucket, then sorted: lists are short). ``fill`` is a run-time value, so
    that the counting and the filling can share one call site (compile time).

    Called at a build, so the positions are the reference ones: agent i is row r of ``pos``
    (rows by agent, r = i; or by slot of ``order`` where ``by_slot``, the per-step passes' copy,
    which reads the buckets' agents in sequence)."""
    xi, yi = func_xy(pos, b, r)
    lo, hi = func_cell_ranges(prm, start, ref, b, xi, yi)
    count = 0
    for k in range(9):
        for s in range(lo[k], hi[k]):
            j = order[b, s]
            if j != i:
                row = j
                if ti.static(by_slot):
                    row = s
                xj, yj = func_xy(pos, b, row)
                dx = xi - xj
                dy = yi - yj
                if dx * dx + dy * dy <= prm[PRM.list2]:
                    if fill == 1:
                        v = j  # insertion into the sorted entries before it
                        q = w + count - 1
                        while q >= w and lists[b, q] > v:
                            lists[b, q + 1] = lists[b, q]
                            q -= 1
                        lists[b, q + 1] = v
                    count += 1
    return count


@ti.func
def func_query_list(pos: ti.template(), target: ti.template(), prm: ti.template(),
                    lists: ti.template(), b, i):
    """Agent i's result (:func:`func_finish`) from its list."""
    n = pos.shape[1]
    xi, yi = func_xy(pos, b, i)
    vxi, vyi = func_velocity(pos, b, i, prm[PRM.damping])
    best_d2 = ti.math.inf
    best_j = NO_PAIR
    n_close = 0
    ax = 0.0
    ay = 0.0
    for q in range(lists[b, i], lists[b, i + 1]):
        best_d2, best_j, n_close, ax, ay = func_candidate(pos, prm, b, i, xi, yi, vxi, vyi,
                                                          lists[b, q], best_d2, best_j, n_close,
                                                          ax, ay)
    return func_finish(target, prm, b, i, n, xi, yi, vxi, vyi, best_d2, best_j, n_close, ax, ay)


@ti.func
def func_moved_beyond_skin(pos: ti.template(), ref: ti.template(), prm: ti.template(), b, i):
    """1 where agent i is farther than k / 2 from its reference position (or not finite), else 0."""
    xi, yi = func_xy(pos, b, i)
    dx = xi - ref[b, i, SPOS.ref_x]
    dy = yi - ref[b, i, SPOS.ref_y]
    return ti.select(dx * dx + dy * dy <= prm[PRM.move2], 0, 1)


@ti.func
def func_build_lists_member(pos: ti.template(), prm: ti.template(), start: ti.template(),
                            order: ti.template(), ref: ti.template(), lists: ti.template(),
                            out: ti.template(), b):
    """Member b's lists from its new grid, serially: where they fit, ``out[b, OUT.valid]`` = 1, else
    :data:`~.grid.NO_LISTS`; ``out[b, OUT.need]`` the entries they need."""
    n = pos.shape[1]
    run = n + 1
    fits = 1
    for phase in range(2):  # 0: count (where each list starts), 1: fill; one call site
        if phase == 0 or fits == 1:
            for i in range(n):
                if phase == 0:
                    lists[b, i] = run
                c = func_list_agent(pos, prm, start, order, ref, lists, b, i, i, lists[b, i],
                                    phase, False)
                if phase == 0:
                    run += c
            if phase == 0:
                lists[b, n] = run
                out[b, OUT.need] = ti.cast(run - (n + 1), ti.f64)
                fits = ti.select(run <= lists.shape[1], 1, 0)
    out[b, OUT.valid] = ti.select(fits == 1, 1.0, NO_LISTS)


@ti.func
def func_proximity_member(pos: ti.template(), target: ti.template(), prm: ti.template(),
                          bucket: ti.template(), counts: ti.template(), start: ti.template(),
                          order: ti.template(), ref: ti.template(), lists: ti.template(),
                          acc: ti.template(), out: ti.template(), b):
    """Member b's proximity, serially (the fused kernels): the grid and its lists rebuilt where
    they no longer hold (:mod:`.grid`), then every agent queried from its list (or, where
    the lists did not fit, over its cells); writes ``acc[b]`` (the push, m/s^2) and ``out[b]``
    (:data:`~.grid.OUT`)."""
    n = pos.shape[1]
    rebuild = 0
    if out[b, OUT.valid] == 0.0:
        rebuild = 1
    else:
        for i in range(n):
            rebuild |= func_moved_beyond_skin(pos, ref, prm, b, i)
    if rebuild == 1:
        func_grid_build_member(pos, prm, bucket, counts, start, order, b)
        for i in range(n):
            xi, yi = func_xy(pos, b, i)
            ref[b, i, SPOS.ref_x] = xi
            ref[b, i, SPOS.ref_y] = yi
        func_build_lists_member(pos, prm, start, order, ref, lists, out, b)
        out[b, OUT.builds] += 1.0
    best_d2 = ti.math.inf
    best_i = NO_PAIR
    best_j = NO_PAIR
    total = 0
    if out[b, OUT.valid] == 1.0:
        for i in range(n):
            d2, j, nc, ax, ay = func_query_list(pos, target, prm, lists, b, i)
            acc[b, i, 0] = ax
            acc[b, i, 1] = ay
            total += nc
            if d2 < best_d2:  # i increases: a tie keeps the smallest i
                best_d2 = d2
                best_i = i
                best_j = j
    else:  # the lists did not fit
        for i in range(n):
            d2, j, nc, ax, ay = func_scan_cells(pos, target, prm, start, order, ref, b, i)
            acc[b, i, 0] = ax
            acc[b, i, 1] = ay
            total += nc
            if d2 < best_d2:
                best_d2 = d2
                best_i = i
                best_j = j
    out[b, OUT.min_d] = ti.sqrt(best_d2)
    out[b, OUT.min_i] = ti.cast(best_i, ti.f64)
    out[b, OUT.min_j] = ti.cast(best_j, ti.f64)
    out[b, OUT.n_coll] = ti.cast(total, ti.f64)
