"""All-pairs proximity of the agents on a hashed uniform grid, in Taichi (issue #11).

Every (sub-)step, for each ensemble member b, a uniform 2-D grid of cell size ``h`` (at least
every interaction radius) is built over the member's N agents by a counting sort (bucket of each
agent, bucket counts, prefix sum, scatter) and queried per agent over the 3 x 3 cells around it.
One query gives, per step: the closest pair (i, j) within the search radius, the number of pairs
closer than the collision distance ``2 vehicle.radius``, and each agent's repulsive acceleration
from every agent closer than the safety radius d_s (:mod:`ti_encircle.backends.numpy.proximity` computes
the same with SciPy's k-d tree, sharing no code with this module; docs/collisions.md).

Domain: a hashed grid
---------------------
Positions are unbounded (the swarm follows a moving target, and a diverging run may fly off), so
cells are not laid out over a bounding box: cell coordinates ``(floor(x / h), floor(y / h))``,
taken relative to the member's leader (row 0) and clamped to +-2^30, are hashed into a table of
``T`` buckets (the smallest power of two >= 2 N, :func:`table_size`), as Warp's HashGrid does.
The hash (:func:`func_hash`) keeps locality: the table is a Wx x Wy block of cells laid out row by
row, and each block of the plane is shifted by a spatial hash of its block coordinates, so
neighbouring cells are neighbouring buckets (the 3 x 3 query of a cell inside its block reads 3
contiguous runs) while a swarm spread over many blocks (a long line, a wide ring) still fills the
table evenly. Memory is O(N) whatever the spread, no per-step bounding-box reduction is needed,
and an outlier far away costs nothing. Two cells that share a bucket only add candidates, which
the distance test rejects; a bucket that two of the 3 x 3 cells share is visited once. So every
pair within ``h`` is found exactly once. Taking coordinates relative to the leader keeps
``x / h`` small for a swarm far from the origin (e.g. at 1e12 m); clamping is monotone, so agents
beyond 2^30 cells from the leader share a border cell and are still all compared (correct, only
slower).

Cell size: ``h = search_radius * (1 + 1e-6)`` (:data:`CELL_MARGIN`), so that rounding of
``x / h`` can never put two agents at distance <= ``search_radius`` two cells apart while the
swarm's extent is below about 1e9 cells.

The target
----------
The target is not put in the grid: it is one point, so each agent measures its distance to it
directly (O(1) per agent). Where ``include_target`` is set, it counts as an obstacle of the same
size as a vehicle: it is reported as agent index ``N`` in a closest pair, counted in the
collisions, and repels agents closer than d_s like an agent (it is not itself pushed).

Two launch styles
-----------------
(a) Inside a fused kernel whose outermost parallel loop runs over members (and a serial time loop
    inside): :func:`func_grid_build_member` and :func:`func_query_member` run as serial inner loops
    for member b (:func:`.proximity_kernels.kernel_proximity_fused` shows the call sequence).
(b) As top-level parallel passes of a per-step kernel (:mod:`.proximity_passes`): assign,
    :func:`func_grid_prefix_member`, a scatter that also copies each agent's position and
    velocity into ``spos`` in bucket order, a sort of each bucket, :func:`func_query_slot`, then
    a reduction.
Both give bit-identical results: the scatter of (b) is followed by a sort of each bucket by agent
index, so a bucket holds its agents in the same order as the serial scatter of (a), the same
values are read (from ``pos`` by agent in (a), from ``spos`` by slot in (b)), and every sum is
taken in the same order.

Arrays (batch first; all ndarrays, no fields)
---------------------------------------------
``pos`` (B, N, >= 2): agent positions in columns 0, 1, m (a (B, N, 2) array or the engine's state
(B, N, 20), float64 or float32). ``target`` (B, >= 2): the target position in columns 0, 1 (the
engine's (B, 6) target). Workspace (:func:`allocate_workspace`): ``bucket`` (B, N) i32, ``counts``
(B, T) i32 (all zero between calls), ``start`` (B, T + 1) i32, ``order`` (B, N) i32, ``rank``
(B, N) i32, ``spos`` (B, N, 4) f64 (positions, m, and velocities, m/s: by agent for the fused
kernels, by slot for (b)); per-slot results ``near_d2`` (B, N) f64 (m^2), ``near_j`` (B, N) i32;
``acc`` (B, N, 2) f64 (m/s^2) by agent; per member ``out`` (B, N_OUT) f64 (layout ``O_*``) and
``keys`` (B,) i64. Parameters ``prm`` (N_PRM,) f64
(layout ``P_*``, :func:`pack_params`).

Importing this module defines the kernels but compiles nothing and does not call ``ti.init``.
"""


import math
import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

import numpy as np  # noqa: E402
import taichi as ti  # noqa: E402

from .repulsion import func_pair_terms  # noqa: E402

__all__ = [
    "CELL_MARGIN", "table_size", "pack_params", "allocate_workspace",
    "func_grid_build_member", "func_query_member", "func_grid_prefix_member", "func_query_agent",
    "func_query_slot",
]

#: Relative margin of the cell size over the search radius (see the module docstring).
CELL_MARGIN = 1e-6
#: Cell coordinates are clamped to +-CLAMP (relative to the leader) before hashing.
CLAMP = float(2**30)
HASH_X, HASH_Y = 73856093, 19349663  # the primes of Teschner et al. (2003)

# ``prm`` (float64): the query's constants.
P_INV_H, P_SEARCH2, P_COLL2, P_DS, P_GAIN, P_CAP, P_TARGET, P_MASK, P_BLOCK, P_WX, P_WY = range(11)
P_DAMP = 11  # c of the damping term, 1/s (docs/collisions.md, "Avoidance")
N_PRM = 12
# ``out`` (B, N_OUT) float64: the step's result per member.
O_MIN_D, O_MIN_I, O_MIN_J, O_N_COLL = range(4)
N_OUT = 4
#: ``out[b, O_MIN_I]`` and ``O_MIN_J`` where no pair is within the search radius.
NO_PAIR = -1
#: ``keys[b]`` before the tie-break pass (larger than any i (N + 1) + j).
KEY_NONE = 2**62

pos_3 = ti.types.ndarray(ndim=3)
tgt_2 = ti.types.ndarray(ndim=2)
f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
f64_3 = ti.types.ndarray(dtype=ti.f64, ndim=3)
i32_2 = ti.types.ndarray(dtype=ti.i32, ndim=2)
i64_1 = ti.types.ndarray(dtype=ti.i64, ndim=1)


def table_size(n_agents: int) -> int:
    """T, the number of hash buckets for N agents: the smallest power of two >= max(2 N, 16)."""
    return 1 << max(4, (2 * max(1, int(n_agents)) - 1).bit_length())


def pack_params(n_agents: int, *, search_radius: float, collision_distance: float,
                safety_radius: float = 0.0, gain: float = 0.0, max_accel: float | None = None,
                include_target: bool = True, damping: float = 0.0,
                block: int = 256) -> np.ndarray:
    """The ``prm`` array of the kernels.

    Parameters
    ----------
    n_agents : int
        N, rows of ``pos`` (leader and followers).
    search_radius : float
        m; pairs up to this distance are found (the closest pair is reported only within it). Must be
        at least ``collision_distance`` and ``safety_radius``; the cell size is
        ``search_radius (1 + CELL_MARGIN)``.
    collision_distance : float
        m; pairs strictly closer count as collisions (``2 vehicle.radius``).
    safety_radius : float
        d_s, m; agents strictly closer repel (0: no repulsion).
    gain : float
        k, m/s^2: the repulsion of one pair at contact (:func:`func_repulsion_pair`).
    max_accel : float, optional
        m/s^2: the cap on the norm of an agent's summed repulsion (default ``gain``).
    include_target : bool
        Whether the target counts as an obstacle (agent index N).
    damping : float
        c, 1/s: the damping of the relative velocity of pairs closer than d_s (0: none; then the
        positions' arrays need only columns 0, 1; else columns 2, 3 are the velocities, m/s).
    block : int
        Agents per parallel task of the per-step passes.
    """
    search = float(search_radius)
    if not (search > 0 and math.isfinite(search)):
        raise ValueError(f"search_radius must be a finite number > 0, got {search_radius!r}")
    if collision_distance > search or safety_radius > search:
        raise ValueError(f"search_radius {search:g} m is below collision_distance "
                         f"{collision_distance:g} m or safety_radius {safety_radius:g} m")
    prm = np.zeros(N_PRM)
    prm[P_INV_H] = 1.0 / (search * (1.0 + CELL_MARGIN))
    prm[P_SEARCH2] = search * search
    prm[P_COLL2] = float(collision_distance) ** 2
    prm[P_DS] = float(safety_radius)
    prm[P_GAIN] = float(gain)
    prm[P_CAP] = float(gain if max_accel is None else max_accel)
    prm[P_TARGET] = 1.0 if include_target else 0.0
    prm[P_DAMP] = float(damping)
    t = table_size(n_agents)
    prm[P_MASK] = float(t - 1)
    bits = t.bit_length() - 1
    prm[P_WX] = float((bits + 1) // 2)  # log2 of the block's width Wx = 2^ceil(log2(T) / 2)
    prm[P_WY] = float(bits // 2)  # log2 of its height Wy = T / Wx
    prm[P_BLOCK] = float(max(1, int(block)))
    return prm


def allocate_workspace(batch: int, n_agents: int, make=np.zeros) -> dict:
    """The grid's work and result arrays for B members of N agents (O(B N) memory).

    Parameters
    ----------
    make : callable, optional
        ``make(shape, dtype)``; NumPy by default, or e.g.
        ``lambda s, d: ti.ndarray(d, s)`` to keep them on the device between steps.

    Returns
    -------
    dict
        ``bucket``, ``counts`` (zeros: the kernels expect and leave it so), ``start``, ``order``,
        ``rank``, ``spos``, ``near_d2``, ``near_j``, ``acc``, ``out``, ``keys`` (shapes in the
        module docstring).
    """
    t = table_size(n_agents)
    b, n = int(batch), int(n_agents)
    return {
        "bucket": make((b, n), np.int32), "counts": make((b, t), np.int32),
        "start": make((b, t + 1), np.int32), "order": make((b, n), np.int32),
        "rank": make((b, n), np.int32), "spos": make((b, n, 4), np.float64),
        "near_d2": make((b, n), np.float64), "near_j": make((b, n), np.int32),
        "acc": make((b, n, 2), np.float64),
        "out": make((b, N_OUT), np.float64), "keys": make((b,), np.int64),
    }


# ----------------------------------------------------------------------------- device helpers
@ti.func
def func_cell(pos: ti.template(), b, i, prm: ti.template()):
    """Cell coordinates (cx, cy) (int64) of agent i of member b, relative to its leader (row 0)."""
    return func_cell_at(ti.cast(pos[b, i, 0], ti.f64), ti.cast(pos[b, i, 1], ti.f64),
                        ti.cast(pos[b, 0, 0], ti.f64), ti.cast(pos[b, 0, 1], ti.f64), prm)


@ti.func
def func_cell_at(x, y, x0, y0, prm: ti.template()):
    """Cell coordinates (cx, cy) (int64) of the point (x, y) relative to the leader at (x0, y0)."""
    inv_h = prm[P_INV_H]
    cx = ti.floor(ti.min(ti.max((x - x0) * inv_h, -CLAMP), CLAMP))
    cy = ti.floor(ti.min(ti.max((y - y0) * inv_h, -CLAMP), CLAMP))
    return ti.cast(cx, ti.i64), ti.cast(cy, ti.i64)


@ti.func
def func_hash(cx, cy, prm: ti.template()):
    """Bucket of cell (cx, cy), always in [0, T).

    The table is a Wx x Wy block of cells (Wx Wy = T), laid out row by row, so that neighbouring
    cells of a block are neighbouring buckets (cache locality of the 3 x 3 query). Each block
    (sx, sy) = (floor(cx / Wx), floor(cy / Wy)) of the plane is shifted by the spatial hash
    (sx p1) xor (sy p2) (Teschner's primes), so that a swarm spread over many blocks (a long line,
    a wide ring) still fills the whole table evenly.
    """
    mask = ti.cast(prm[P_MASK], ti.i64)
    bx = ti.cast(prm[P_WX], ti.i64)  # log2 Wx
    by = ti.cast(prm[P_WY], ti.i64)  # log2 Wy
    sx = cx >> bx  # arithmetic shifts: floor(cx / Wx) also for cx < 0
    sy = cy >> by
    local = (cx & ((1 << bx) - 1)) + ((cy & ((1 << by) - 1)) << bx)
    return ti.cast((local + ((sx * HASH_X) ^ (sy * HASH_Y))) & mask, ti.i32)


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
def func_visit(pos: ti.template(), prm: ti.template(), order: ti.template(), b, i, xi, yi, vxi,
               vyi, lo, hi, by_slot: ti.template(), best_d2_in, best_j_in, n_close_in, ax_in,
               ay_in):
    """Agent i (at xi, yi, velocity vxi, vyi) against the agents in slots lo..hi-1 of ``order``
    (rows of ``pos``: slots where ``by_slot``, else agents): the running results, updated."""
    best_d2 = best_d2_in
    best_j = best_j_in
    n_close = n_close_in
    ax = ax_in
    ay = ay_in
    search2 = prm[P_SEARCH2]
    coll2 = prm[P_COLL2]
    damp = prm[P_DAMP]
    for s in range(lo, hi):
        j = order[b, s]
        if j != i:
            r = j
            if ti.static(by_slot):
                r = s
            dvx = 0.0
            dvy = 0.0
            if damp > 0.0:  # velocities in columns 2, 3 (read only with damping)
                dvx = vxi - ti.cast(pos[b, r, 2], ti.f64)
                dvy = vyi - ti.cast(pos[b, r, 3], ti.f64)
            d2, fx, fy = func_pair_terms(xi, yi, ti.cast(pos[b, r, 0], ti.f64),
                                         ti.cast(pos[b, r, 1], ti.f64), dvx, dvy, i, j,
                                         prm[P_DS], prm[P_GAIN], damp)
            ax += fx
            ay += fy
            if j > i and d2 <= search2:
                if d2 < best_d2 or (d2 == best_d2 and j < best_j):
                    best_d2 = d2
                    best_j = j
                if d2 < coll2:
                    n_close += 1
    return best_d2, best_j, n_close, ax, ay


@ti.func
def func_query_agent(pos: ti.template(), target: ti.template(), prm: ti.template(),
                     start: ti.template(), order: ti.template(), b, i):
    """:func:`func_query_point` of agent i, ``pos`` by agent (row 0 the leader)."""
    return func_query_point(pos, target, prm, start, order, b, i, i, ti.cast(pos[b, 0, 0], ti.f64),
                            ti.cast(pos[b, 0, 1], ti.f64), False)


@ti.func
def func_query_slot(spos: ti.template(), target: ti.template(), prm: ti.template(),
                    start: ti.template(), order: ti.template(), b, s, x0, y0):
    """:func:`func_query_point` of the agent in slot s, ``spos`` by slot, the leader at (x0, y0)."""
    return func_query_point(spos, target, prm, start, order, b, order[b, s], s, x0, y0, True)


@ti.func
def func_query_point(pos: ti.template(), target: ti.template(), prm: ti.template(),
                     start: ti.template(), order: ti.template(), b, i, r, x0, y0,
                     by_slot: ti.template()):
    """Query of agent i of member b (row r of ``pos``: agents, r = i, or slots of ``order`` where
    ``by_slot``) over the 3 x 3 cells around it, cells relative to the leader at (x0, y0) (m).

    Returns
    -------
    (best_d2, best_j, n_close, ax, ay)
        The smallest squared distance (m^2) to an agent j > i (or the target, j = N) within the
        search radius and that j (ties: the smallest j; ``inf``, -1 if none); the number of
        those j closer than the collision distance; agent i's summed repulsion (m/s^2) from every
        agent (and the target) closer than d_s, its norm capped at ``prm[P_CAP]``.
    """
    n = order.shape[1]
    xi = ti.cast(pos[b, r, 0], ti.f64)
    yi = ti.cast(pos[b, r, 1], ti.f64)
    damp = prm[P_DAMP]
    vxi, vyi = func_velocity(pos, b, r, damp)
    cx, cy = func_cell_at(xi, yi, x0, y0, prm)
    best_d2 = ti.math.inf
    best_j = NO_PAIR
    n_close = 0
    ax = 0.0
    ay = 0.0
    # Fast path: a cell inside its block (not on its edge, no wrap of the table) has its 3 x 3
    # cells in 3 runs of 3 consecutive, distinct buckets: 3 ranges of ``order``. Both paths
    # visit the buckets in the same order (rows dy = -1, 0, 1, each left to right).
    wx = ti.cast(1, ti.i64) << ti.cast(prm[P_WX], ti.i64)
    wy = ti.cast(1, ti.i64) << ti.cast(prm[P_WY], ti.i64)
    lx = cx & (wx - 1)
    ly = cy & (wy - 1)
    tc = ti.cast(func_hash(cx, cy, prm), ti.i64)
    last = ti.cast(prm[P_MASK], ti.i64)
    if lx >= 1 and lx <= wx - 2 and ly >= 1 and ly <= wy - 2 and tc - 1 - wx >= 0 \
            and tc + 1 + wx <= last:
        for dy in ti.static(range(-1, 2)):
            t = ti.cast(tc + dy * wx, ti.i32)
            best_d2, best_j, n_close, ax, ay = func_visit(
                pos, prm, order, b, i, xi, yi, vxi, vyi, start[b, t - 1], start[b, t + 2], by_slot,
                best_d2, best_j, n_close, ax, ay)
    else:
        buckets = ti.Vector([0] * 9, dt=ti.i32)
        for k in ti.static(range(9)):
            buckets[k] = func_hash(cx + (k % 3 - 1), cy + (k // 3 - 1), prm)
        for k in ti.static(range(9)):
            seen = 0
            for m in ti.static(range(k)):
                if buckets[m] == buckets[k]:
                    seen = 1
            if seen == 0:
                t = buckets[k]
                best_d2, best_j, n_close, ax, ay = func_visit(
                    pos, prm, order, b, i, xi, yi, vxi, vyi, start[b, t], start[b, t + 1], by_slot,
                    best_d2, best_j, n_close, ax, ay)
    search2 = prm[P_SEARCH2]
    coll2 = prm[P_COLL2]
    if prm[P_TARGET] > 0.0:
        dvx = 0.0
        dvy = 0.0
        if damp > 0.0:
            dvx = vxi - ti.cast(target[b, 2], ti.f64)
            dvy = vyi - ti.cast(target[b, 3], ti.f64)
        d2, fx, fy = func_pair_terms(xi, yi, ti.cast(target[b, 0], ti.f64),
                                     ti.cast(target[b, 1], ti.f64), dvx, dvy, i, n, prm[P_DS],
                                     prm[P_GAIN], damp)
        ax += fx
        ay += fy
        if d2 <= search2:
            if d2 < best_d2:  # ties: j = N is the largest index
                best_d2 = d2
                best_j = n
            if d2 < coll2:
                n_close += 1
    norm2 = ax * ax + ay * ay
    cap = prm[P_CAP]
    if norm2 > cap * cap:
        scale = cap / ti.sqrt(norm2)
        ax *= scale
        ay *= scale
    return best_d2, best_j, n_close, ax, ay


# --- style (a): serial inner loops for member b ------------------------------------------------
@ti.func
def func_grid_build_member(pos: ti.template(), prm: ti.template(), bucket: ti.template(),
                           counts: ti.template(), start: ti.template(), order: ti.template(), b):
    """Build member b's grid serially: buckets, counts, prefix sum, scatter in agent order.

    Call from inside a loop over members (the fused kernel): every loop here is serial.
    ``counts[b]`` must be zero on entry and is on exit (as the per-step passes need it).
    """
    n = pos.shape[1]
    for i in range(n):
        cx, cy = func_cell(pos, b, i, prm)
        c = func_hash(cx, cy, prm)
        bucket[b, i] = c
        counts[b, c] += 1
    func_grid_prefix_member(counts, start, b)
    for i in range(n):
        c = bucket[b, i]
        order[b, start[b, c] + counts[b, c]] = i
        counts[b, c] += 1
    for t in range(counts.shape[1]):
        counts[b, t] = 0


@ti.func
def func_query_member(pos: ti.template(), target: ti.template(), prm: ti.template(),
                      start: ti.template(), order: ti.template(), acc: ti.template(),
                      out: ti.template(), b):
    """Query every agent of member b serially: writes ``acc[b]`` and ``out[b]`` (``O_*``)."""
    n = pos.shape[1]
    best_d2 = ti.math.inf
    best_i = NO_PAIR
    best_j = NO_PAIR
    total = 0
    for s in range(n):  # agents in bucket order: neighbouring queries share cells (cache)
        i = order[b, s]
        d2, j, nc, ax, ay = func_query_agent(pos, target, prm, start, order, b, i)
        acc[b, i, 0] = ax
        acc[b, i, 1] = ay
        total += nc
        if d2 < best_d2 or (d2 == best_d2 and i < best_i):  # ties: the smallest i
            best_d2 = d2
            best_i = i
            best_j = j
    out[b, O_MIN_D] = ti.sqrt(best_d2)
    out[b, O_MIN_I] = ti.cast(best_i, ti.f64)
    out[b, O_MIN_J] = ti.cast(best_j, ti.f64)
    out[b, O_N_COLL] = ti.cast(total, ti.f64)


@ti.func
def func_grid_prefix_member(counts: ti.template(), start: ti.template(), b):
    """Serially for member b (both styles): ``start[b, t]`` = sum of counts before t; zeroes
    ``counts[b]`` (the serial scatter's fill cursor; zero again for the next per-step build)."""
    run = 0
    for t in range(counts.shape[1]):
        start[b, t] = run
        run += counts[b, t]
        counts[b, t] = 0
    start[b, counts.shape[1]] = run

