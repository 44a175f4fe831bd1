"""The proximity grid's kernels and host wrappers (issue #11): the fused kernels' way as a
stand-alone kernel (the per-step launch's is :func:`.grid_passes.kernel_proximity_step`),
the pair listing for tests, and :func:`proximity`, the proximity of B members from NumPy arrays
(one step, or a sequence of steps sharing a workspace, so that the grid is reused between them as
in a run). The device functions and layouts are in :mod:`.proximity` and :mod:`.grid_query`;
the engine calls the same functions inside its own kernels (:mod:`.taichi`).

Importing this module defines the kernels but compiles nothing and does not call ``ti.init``.
"""

import numpy as np
import taichi as ti

from .grid import (OUT, PRM, allocate_lists, allocate_workspace, f64_1, f64_2, f64_3, func_cell,
                   func_grid_build_member, func_hash, grow_lists, i32_2, pack_params, pos_3, tgt_2)
from .grid_passes import kernel_proximity_step, launch_proximity_step
from .grid_query import func_proximity_member

__all__ = ["kernel_proximity_fused", "kernel_proximity_step", "kernel_pairs_within",
           "pairs_within", "proximity"]


# ----------------------------------------------------------------------------- kernels
@ti.kernel
def kernel_proximity_fused(pos: pos_3, target: tgt_2, prm: f64_1, bucket: i32_2, counts: i32_2,
                           start: i32_2, order: i32_2, ref: f64_3, lists: i32_2, acc: f64_3,
                           out: f64_2):
    """The fused kernels' way: one task per member checks, rebuilds where needed and queries its
    grid serially (:func:`.grid_query.func_proximity_member`)."""
    ti.loop_config(block_dim=1)
    for b in range(pos.shape[0]):
        func_proximity_member(pos, target, prm, bucket, counts, start, order, ref, lists, acc,
                              out, b)


@ti.kernel
def kernel_pairs_within(pos: pos_3, prm: f64_1, bucket: i32_2, counts: i32_2, start: i32_2,
                        order: i32_2, pairs: i32_2, n_pairs: i32_2):
    """Every pair (b, i, j), i < j, with d^2 <= ``prm[PRM.search2]``, listed from the grid.

    For tests and diagnostics (the step needs only the queries' reductions). ``prm`` with no
    skin (``pack_params(..., skin=0)``): the cells are the search radius.
    ``pairs`` (P, 3) receives (b, i, j) rows in an arbitrary order; ``n_pairs[0, 0]`` the number
    found (rows beyond P are counted but not written). The grid is built serially per member.
    """
    ti.loop_config(block_dim=1)
    for b in range(pos.shape[0]):
        func_grid_build_member(pos, prm, bucket, counts, start, order, b)
    ti.loop_config(block_dim=1)
    for b, i in ti.ndrange(pos.shape[0], pos.shape[1]):
        xi = ti.cast(pos[b, i, 0], ti.f64)
        yi = ti.cast(pos[b, i, 1], ti.f64)
        cx, cy = func_cell(pos, b, i, prm)
        buckets = ti.Vector([0] * 9, dt=ti.i32)
        for k in range(9):  # run-time loops, not unrolled: compile time
            buckets[k] = func_hash(cx + (k % 3 - 1), cy + (k // 3 - 1), prm)
        for k in range(9):
            seen = 0
            for m in range(k):
                if buckets[m] == buckets[k]:
                    seen = 1
            if seen == 0:
                t = buckets[k]
                for s in range(start[b, t], start[b, t + 1]):
                    j = order[b, s]
                    if j > i:
                        dx = xi - ti.cast(pos[b, j, 0], ti.f64)
                        dy = yi - ti.cast(pos[b, j, 1], ti.f64)
                        if dx * dx + dy * dy <= prm[PRM.search2]:
                            slot = ti.atomic_add(n_pairs[0, 0], 1)
                            if slot < pairs.shape[0]:
                                pairs[slot, 0] = b
                                pairs[slot, 1] = i
                                pairs[slot, 2] = j


def pairs_within(pos, radius: float) -> list:
    """The set of pairs within ``radius`` (m) found by the grid, per member: a list of B sets of
    (i, j), i < j (Taichi must be initialised). For tests and diagnostics."""
    pos = np.ascontiguousarray(pos)
    n_b, n = pos.shape[0], pos.shape[1]
    prm = pack_params(n, search_radius=radius, collision_distance=0.0, skin=0.0)
    ws = allocate_workspace(n_b, n)
    cap = max(16, 4 * n_b * n)
    while True:
        pairs = np.zeros((cap, 3), dtype=np.int32)
        count = np.zeros((1, 1), dtype=np.int32)
        kernel_pairs_within(pos, prm, ws["bucket"], ws["counts"], ws["start"], ws["order"],
                            pairs, count)
        if int(count[0, 0]) <= cap:
            break
        cap = int(count[0, 0])
    sets = [set() for _ in range(n_b)]
    for b, i, j in pairs[: int(count[0, 0])].tolist():
        sets[b].add((i, j))
    return sets


# ----------------------------------------------------------------------------- host wrapper
def proximity(pos, target, *, search_radius: float, collision_distance: float,
              safety_radius: float = 0.0, gain: float = 0.0, max_accel: float | None = None,
              include_target: bool = True, damping: float = 0.0, style: str = "per_step",
              block: int = 256, skin: float | None = None,
              workspace: dict | None = None) -> dict:
    """The proximity of B members on the Taichi grid (Taichi must be initialised).

    Parameters
    ----------
    pos : ndarray, shape (B, N, 2) or (B, N, >= 2)
        Agent positions, m (columns 0, 1; with damping, velocities in columns 2, 3, m/s); row 0
        is the leader.
    target : ndarray, shape (B, >= 2)
        Target positions, m (columns 0, 1; with damping, its velocity in 2, 3).
    style : {"per_step", "fused"}
        The per-step launch's passes, or the fused kernels' serial query.
    workspace : dict, optional
        From :func:`allocate_workspace` (the lists of :func:`allocate_lists` are added to it
        where missing, and grown where a build needs more room). Not given: a fresh one, so the
        grid is built. Given: the grid of the last call with it is reused where it still holds,
        as between the steps of a run (the results are the same either way).
    Other parameters : see :func:`pack_params`.

    Returns
    -------
    dict
        ``min_distance`` (B,) m (``inf`` where no pair is within ``search_radius``), ``pair`` (B, 2)
        int (i < j, j = N for the target; -1 where none), ``n_collisions`` (B,) int (pairs closer
        than ``collision_distance``), ``acc`` (B, N, 2) m/s^2 (the repulsion), ``builds`` (B,)
        int (builds of the grid with this workspace so far).
    """
    pos = np.ascontiguousarray(pos)
    target = np.ascontiguousarray(target)
    if pos.ndim != 3 or pos.shape[2] < 2 or target.ndim != 2 or target.shape[0] != pos.shape[0]:
        raise ValueError(f"expected pos (B, N, 2) and target (B, 2), got {pos.shape} and "
                         f"{target.shape}")
    n_b, n = pos.shape[0], pos.shape[1]
    prm = pack_params(n, search_radius=search_radius, collision_distance=collision_distance,
                      safety_radius=safety_radius, gain=gain, max_accel=max_accel,
                      include_target=include_target, damping=damping, block=block, skin=skin)
    ws = workspace if workspace is not None else allocate_workspace(n_b, n)
    if "lists" not in ws:
        ws.update(allocate_lists(n_b, n))
    if style == "fused":
        kernel_proximity_fused(pos, target, prm, ws["bucket"], ws["counts"], ws["start"],
                               ws["order"], ws["spos"], ws["lists"], ws["acc"], ws["out"])
        grow_lists(ws)
    elif style == "per_step":
        launch_proximity_step(pos, target, prm, ws)
    else:
        raise ValueError(f"style must be 'per_step' or 'fused', got {style!r}")
    out = np.asarray(ws["out"])
    return {
        "min_distance": out[:, OUT.min_d].copy(),
        "pair": out[:, [OUT.min_i, OUT.min_j]].astype(np.int64),
        "n_collisions": out[:, OUT.n_coll].astype(np.int64),
        "acc": np.array(ws["acc"]),
        "builds": out[:, OUT.builds].astype(np.int64),
    }
