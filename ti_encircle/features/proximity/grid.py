"""All-pairs proximity of the agents: a hashed uniform grid and a neighbour list with a skin (issue #11).

Every (sub-)step, for each ensemble member b, the engine needs the closest pair within the search
radius, the number of pairs closer than the collision distance ``2 vehicle.radius`` and each
agent's repulsive acceleration from every agent closer than the safety radius d_s
(:mod:`.numpy_pairs` computes the same with SciPy's k-d tree, sharing no
code with this module; docs/collisions.md).

A grid rebuilt only when it has to be
-------------------------------------
The grid is built over the member's N agents by a counting sort (bucket of each agent, bucket
counts, prefix sum, scatter), with a cell size ``h`` of the search radius s plus a skin k
(``k = SKIN_FRACTION s``). Each build keeps every agent's position at build time (the reference,
``spos[b, :, 4:6]``). While no agent has moved more than k / 2 from its reference, every pair now
within s was within s + k at the build (triangle inequality), so it is found from the build's
cells; the first query of a step checks that and rebuilds otherwise (or on the run's first step).
Each build also keeps, per agent, the list of agents within s + k (a Verlet list, as
molecular-dynamics codes do), so that a step between builds reads one short list per agent, in
agent order. Where the lists do not fit in their array, the build's 3 x 3 cells are queried
instead until the next build, and the host grows the array (:func:`grow_lists`: the per-step
launch after that step's launch, the fused loop after its chunk of steps). Every query
visits an agent's candidates in increasing index (:mod:`.grid_query`), so every sum is taken
in the same order whatever the grid, the skin, the lists or the build times: the results do not
depend on when the grid was built, are those of a grid built every step, and the two launch
styles (:mod:`.grid_passes` for the per-step launch, :mod:`.grid_query` serially for the
fused kernels) agree bit for bit. Candidates beyond d_s add an exact zero.

Domain: a hashed grid
---------------------
Positions are unbounded (the swarm follows a moving target, and a diverging run may fly off), so
cells are not laid out over a bounding box: cell coordinates ``(floor(x / h), floor(y / h))``,
taken relative to the member's leader (row 0) at the build and clamped to +-2^30, are hashed into a
table of ``T`` buckets (the smallest power of two >= 2 N, :func:`table_size`), as Warp's HashGrid
does. The hash (:func:`func_hash`) keeps locality: the table is a Wx x Wy block of cells laid out
row by row, and each block of the plane is shifted by a spatial hash of its block coordinates, so
neighbouring cells are neighbouring buckets while a swarm spread over many blocks (a long line, a
wide ring) still fills the table evenly. Memory is O(N) whatever the spread, no per-step
bounding-box reduction is needed, and an outlier far away costs nothing. Two cells that share a
bucket only add candidates, which the distance test rejects; a bucket that two of the 3 x 3 cells
share is visited once. Taking coordinates relative to the leader keeps ``x / h`` small for a swarm
far from the origin (e.g. at 1e12 m); clamping is monotone, so agents beyond 2^30 cells from the
leader share a border cell and are still all compared (correct, only slower).

Cell size: ``h = (s + k) (1 + CELL_MARGIN)``, and a list keeps the agents with
``d^2 <= (s + k)^2 (1 + CELL_MARGIN)`` (``PRM.list2``), so that rounding of ``x / h`` or of a
distance can never lose a pair while the swarm's extent is below about 1e9 cells.

The target
----------
The target is not put in the grid: it is one point, so each agent measures its distance to it
directly (O(1) per agent). Where ``include_target`` is set, it counts as an obstacle of the same
size as a vehicle: it is reported as agent index ``N`` in a closest pair, counted in the
collisions, and repels agents closer than d_s like an agent (it is not itself pushed).

Arrays (batch first; all ndarrays, no fields)
---------------------------------------------
``pos`` (B, N, >= 2): agent positions in columns 0, 1, m (a (B, N, 2) array or the engine's state
(B, N, 20), float64 or float32; columns 2, 3 the velocities, m/s, read only with damping).
``target`` (B, >= 2): the target position in columns 0, 1 (the engine's (B, 6) target).
Workspace (:func:`allocate_workspace`): ``bucket`` (B, N) i32, ``counts`` (B, T) i32 (all zero
between calls), ``start`` (B, T + 1) i32, ``order`` (B, N) i32, ``rank`` (B, N) i32, ``spos``
(B, N, 6) f64 (columns 0..3: the fused kernels' copy of positions, m, and velocities, m/s; 4, 5:
the reference positions of the last build, m); per-agent results ``near_d2`` (B, N) f64 (m^2),
``near_j`` (B, N) i32; ``acc`` (B, N, 2) f64 (m/s^2); per member ``out`` (B, OUT.width) f64 (columns
:data:`OUT`: the step's results and the build's bookkeeping; all zero before a run's first step) and
``keys`` (B + 1,) i64. The lists (:func:`allocate_lists`): ``lists`` (B, N + 1 + C) i32, agent i's
list in ``lists[b, lists[b, i]:lists[b, i + 1]]`` (its first N + 1 columns hold where each list
starts, the C columns after them the entries).
Parameters ``prm`` (PRM.width,) f64 (named columns :data:`PRM`, :func:`pack_params`).

Importing this module defines the device functions but compiles nothing and does not call
``ti.init``.
"""


import math
import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

import numpy as np  # noqa: E402
import taichi as ti  # noqa: E402

from ...core.columns import Columns  # noqa: E402

__all__ = [
    "CELL_MARGIN", "SKIN_FRACTION", "LIST_ENTRIES_PER_AGENT", "PRM", "OUT", "SPOS", "table_size",
    "pack_params", "allocate_workspace", "allocate_lists", "grow_lists", "func_cell", "func_cell_at", "func_hash",
    "func_grid_build_member", "func_grid_prefix_member",
]

#: Relative margin of the cell size over the search radius (see the module docstring).
CELL_MARGIN = 1e-6
#: Cell coordinates are clamped to +-CLAMP (relative to the leader) before hashing.
CLAMP = float(2**30)
HASH_X, HASH_Y = 73856093, 19349663  # the primes of Teschner et al. (2003)

#: ``prm`` (float64): the query's constants, by name (``prm[PRM.gain]``; :func:`pack_params`).
#: ``radius``, ``gain``, ``max_accel``, ``damping`` are ``safety.radius`` (d_s, m), ``.gain``
#: (k, m/s^2), ``.max_accel`` (the cap, m/s^2), ``.damping`` (c, 1/s; docs/collisions.md,
#: "Avoidance"), as :class:`~.config.SafetyConfig` and :class:`~.config.ProximitySpec` name them;
#: ``inv_h`` 1 / h (1/m); ``search2``, ``coll2`` the squared search radius and collision distance
#: (m^2); ``target`` 1 where the target is an obstacle; ``mask`` T - 1, ``wx``, ``wy`` log2 of the
#: hash block's width and height (:func:`func_hash`); ``block`` agents per task of the per-step
#: passes; ``list2`` (s + k)^2 (1 + CELL_MARGIN), m^2: a list keeps the agents this close at the
#: build; ``move2`` (k / 2)^2, m^2: the build holds while no agent has moved farther from its
#: reference.
PRM = Columns("safety", ("inv_h", "search2", "coll2", "radius", "gain", "max_accel", "target",
                         "mask", "block", "wx", "wy", "damping", "list2", "move2"))
#: ``out`` (B, OUT.width) float64: the step's result per member (``min_d`` the closest pair's
#: distance, m, ``min_i``, ``min_j`` its agents, ``n_coll`` the pairs closer than the collision
#: distance), then the build's bookkeeping: ``valid`` 0 where no build holds (before the first
#: step), 1 where the last build and its lists hold, 2 (:data:`NO_LISTS`) where the last build
#: holds but its lists did not fit (the cells are queried); ``builds`` so far this run; ``need``
#: the list entries the last build needed (all agents); ``rebuild`` 1 where the per-step kernel
#: rebuilds member b's grid in this launch.
OUT = Columns("proximity results", ("min_d", "min_i", "min_j", "n_coll", "valid", "builds",
                                    "need", "rebuild"))
#: ``out[b, OUT.valid]`` where the last build's lists did not fit in ``lists``.
NO_LISTS = 2.0
#: ``spos`` (B, N, SPOS.width) float64: the fused kernels' copy of the positions (m) and velocities
#: (m/s), then the reference positions of the last build (``ref_x``, ``ref_y``, m).
SPOS = Columns("proximity positions", ("x", "y", "vx", "vy", "ref_x", "ref_y"))
#: The skin k as a fraction of the search radius s (the module docstring): a larger skin means
#: fewer builds and longer lists. The results do not depend on it.
SKIN_FRACTION = 0.5
#: The lists' capacity at the start of a run, entries per agent (it grows where a build needs more).
LIST_ENTRIES_PER_AGENT = 16
#: ``out[b, OUT.min_i]`` and ``OUT.min_j`` where no pair is within the search radius.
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
                block: int = 256, skin: float | None = None) -> np.ndarray:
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
    skin : float, optional
        k, m (default ``SKIN_FRACTION search_radius``): the grid's cells and lists reach s + k,
        and hold while no agent has moved k / 2 (0: a build at every step where anything moved).
    """
    search = float(search_radius)
    if not (search > 0 and math.isfinite(search)):
        raise ValueError(f"search_radius must be a finite number > 0, got {search_radius!r}")
    if collision_distance > search or safety_radius > search:
        raise ValueError(f"search_radius {search:g} m is below collision_distance "
                         f"{collision_distance:g} m or safety_radius {safety_radius:g} m")
    k = SKIN_FRACTION * search if skin is None else float(skin)
    if not (k >= 0 and math.isfinite(k)):
        raise ValueError(f"skin must be a finite number >= 0, got {skin!r}")
    t = table_size(n_agents)
    bits = t.bit_length() - 1
    return PRM.pack(
        inv_h=1.0 / ((search + k) * (1.0 + CELL_MARGIN)),
        list2=(search + k) ** 2 * (1.0 + CELL_MARGIN),
        move2=(0.5 * k) ** 2, search2=search * search, coll2=float(collision_distance) ** 2,
        radius=float(safety_radius), gain=float(gain),
        max_accel=float(gain if max_accel is None else max_accel),
        target=1.0 if include_target else 0.0, damping=float(damping), mask=float(t - 1),
        wx=float((bits + 1) // 2),  # log2 of the block's width Wx = 2^ceil(log2(T) / 2)
        wy=float(bits // 2),  # log2 of its height Wy = T / Wx
        block=float(max(1, int(block))))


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
        ``rank``, ``spos``, ``near_d2``, ``near_j``, ``acc``, ``out`` (zeros: no build yet),
        ``keys`` (shapes in the module docstring).
    """
    t = table_size(n_agents)
    b, n = int(batch), int(n_agents)
    return {
        "bucket": make((b, n), np.int32), "counts": make((b, t), np.int32),
        "start": make((b, t + 1), np.int32), "order": make((b, n), np.int32),
        "rank": make((b, n), np.int32), "spos": make((b, n, SPOS.width), np.float64),
        "near_d2": make((b, n), np.float64), "near_j": make((b, n), np.int32),
        "acc": make((b, n, 2), np.float64),
        "out": make((b, OUT.width), np.float64), "keys": make((b + 1,), np.int64),
    }


def allocate_lists(batch: int, n_agents: int, capacity: int | None = None, make=np.zeros) -> dict:
    """The neighbour lists: ``lists`` (B, N + 1 + C) int32 (layout in the module docstring),
    C = ``capacity`` (default ``LIST_ENTRIES_PER_AGENT N``) entries per member."""
    b, n = int(batch), int(n_agents)
    cap = max(16, int(capacity if capacity is not None else LIST_ENTRIES_PER_AGENT * n))
    return {"lists": make((b, n + 1 + cap), np.int32)}


def grow_lists(ws: dict) -> bool:
    """Grow ``ws["lists"]`` where a build's lists did not fit (``out[b, OUT.valid]`` =
    :data:`NO_LISTS`: those members were queried over their cells, with the same results), so
    that they rebuild with lists at their next step; the other members keep theirs. Returns
    whether the array was replaced (kernels launched with the old one take the new one)."""
    out = ws["out"]
    short = out[:, OUT.valid] == NO_LISTS
    if not short.any():
        return False
    old = ws["lists"]
    n = ws["acc"].shape[1]
    need = int(out[short, OUT.need].max())
    new = allocate_lists(old.shape[0], n, capacity=need + need // 4 + 16)["lists"]
    new[:, :old.shape[1]] = old  # the lists' starts are absolute columns: they stay valid
    ws["lists"] = new
    out[short, OUT.valid] = 0.0
    return True


# ----------------------------------------------------------------------------- device helpers
@ti.func
def func_cell(pos: ti.template(), b, i, prm: ti.template()):
    """Cell coordinates (cx, cy) (int64) of agent i of member b, relative to its leader (row 0)."""
    return func_cell_at(ti.cast(pos[b, i, 0], ti.f64), ti.cast(pos[b, i, 1], ti.f64),
                        ti.cast(pos[b, 0, 0], ti.f64), ti.cast(pos[b, 0, 1], ti.f64), prm)


@ti.func
def func_cell_at(x, y, x0, y0, prm: ti.template()):
    """Cell coordinates (cx, cy) (int64) of the point (x, y) relative to the leader at (x0, y0)."""
    inv_h = prm[PRM.inv_h]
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
    mask = ti.cast(prm[PRM.mask], ti.i64)
    bx = ti.cast(prm[PRM.wx], ti.i64)  # log2 Wx
    by = ti.cast(prm[PRM.wy], ti.i64)  # log2 Wy
    sx = cx >> bx  # arithmetic shifts: floor(cx / Wx) also for cx < 0
    sy = cy >> by
    local = (cx & ((1 << bx) - 1)) + ((cy & ((1 << by) - 1)) << bx)
    return ti.cast((local + ((sx * HASH_X) ^ (sy * HASH_Y))) & mask, ti.i32)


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
def func_grid_prefix_member(counts: ti.template(), start: ti.template(), b):
    """Serially for member b (both styles): ``start[b, t]`` = sum of counts before t; zeroes
    ``counts[b]`` (the serial scatter's fill cursor; zero again for the next per-step build)."""
    run = 0
    for t in range(counts.shape[1]):
        start[b, t] = run
        run += counts[b, t]
        counts[b, t] = 0
    start[b, counts.shape[1]] = run

