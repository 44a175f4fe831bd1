"""All-pairs proximity of the agents with SciPy's k-d tree: the NumPy reference (issue #11).

The same per-step quantities as :mod:`.grid`, computed independently (no
code shared): the closest pair within a search radius, the number of pairs closer than the
collision distance, and each agent's summed repulsion from every agent closer than the safety
radius d_s (docs/collisions.md). Candidate pairs come from ``cKDTree.query_pairs``; the distance
tests are then made on ``dx^2 + dy^2`` so that a pair exactly at a threshold is classified the
same way as on the grid. The target is a point obstacle of index N (as on the grid).

Definitions (both sides)
------------------------
* closest pair: the (i, j), i < j, with the smallest d_ij^2 among pairs with d_ij <= search
  radius; ties go to the smallest i, then the smallest j; none (``inf``, (-1, -1)) if no pair
  is that close.
* collisions: the number of pairs (agent-agent, and agent-target where the target is included)
  with d_ij < collision distance.
* repulsion on agent i: ``f_i = sum_j [k (1 - d_ij / d_s)^2 - c (1 - d_ij / d_s) (v_i - v_j) . n_ij]
  n_ij``, ``n_ij = (p_i - p_j) / d_ij``, over j with d_ij < d_s (c = ``damping``; coincident
  agents push along x, the larger index to +x, undamped), then capped:
  ``f_i max(1, |f_i| / cap)^-1``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["pair_repulsion", "proximity_reference", "brute_force_pairs"]


def pair_repulsion(d: np.ndarray, safety_radius: float, gain: float) -> np.ndarray:
    """Magnitude k (1 - d / d_s)^2 of one pair's repulsion for d < d_s, else 0; m/s^2.

    The negative derivative of U(d) = (k d_s / 3) (1 - d / d_s)^3 (a C^2 potential that vanishes
    with its first two derivatives at d_s); bounded by k.
    """
    d = np.asarray(d, dtype=np.float64)
    if safety_radius <= 0.0:
        return np.zeros_like(d)
    w = np.where(d < safety_radius, 1.0 - d / safety_radius, 0.0)
    return gain * w * w


def _push(dx, dy, d2, i_idx, j_idx, safety_radius, gain, damping=0.0, dvx=None, dvy=None):
    """Push (fx, fy) of j on i for arrays of pairs (zero where d >= d_s): the repulsion, and
    with ``damping`` c > 0 the damping -c (1 - d / d_s) ((v_i - v_j) . n) n of the relative
    velocity (dvx, dvy) = v_i - v_j along n = (p_i - p_j) / d (none at d = 0)."""
    near = d2 < safety_radius * safety_radius
    d = np.sqrt(d2)
    mag = np.where(near, pair_repulsion(d, safety_radius, gain), 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        ux = np.where(d2 > 0, dx / np.where(d2 > 0, d, 1.0), np.where(i_idx > j_idx, 1.0, -1.0))
        uy = np.where(d2 > 0, dy / np.where(d2 > 0, d, 1.0), 0.0)
    if damping > 0.0:
        closing = np.where(near & (d2 > 0), (1.0 - d / safety_radius) * (dvx * ux + dvy * uy), 0.0)
        mag = mag - damping * closing
    return mag * ux, mag * uy


def _member(pos, tgt, search_radius, collision_distance, safety_radius, gain, cap,
            include_target, damping=0.0, vel=None, tvel=None):
    with np.errstate(over="ignore"):  # squared distances of points 1e300 m apart: inf, i.e. far
        return _member_terms(pos, tgt, search_radius, collision_distance, safety_radius, gain,
                             cap, include_target, damping, vel, tvel)


def _member_terms(pos, tgt, search_radius, collision_distance, safety_radius, gain, cap,
                  include_target, damping, vel, tvel):
    n = pos.shape[0]
    acc = np.zeros((n, 2))
    tree = cKDTree(pos)
    # candidates by the max-norm (a superset of the Euclidean disk that cannot overflow at 1e300 m),
    # a hair over the radius: query_pairs compares a rounded distance, the tests below d^2
    pairs = tree.query_pairs(search_radius * (1.0 + 1e-6), p=np.inf, output_type="ndarray")
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    pairs = np.sort(pairs, axis=1)
    i, j = pairs[:, 0], pairs[:, 1]
    dx = pos[i, 0] - pos[j, 0]
    dy = pos[i, 1] - pos[j, 1]
    d2 = dx * dx + dy * dy
    within = d2 <= search_radius * search_radius
    n_coll = int(np.count_nonzero(within & (d2 < collision_distance ** 2)))
    cand_i, cand_j, cand_d2 = i[within], j[within], d2[within]
    if safety_radius > 0 and gain > 0:
        dv = (vel[i] - vel[j]) if damping > 0.0 else (None, None)
        fx, fy = _push(dx, dy, d2, i, j, safety_radius, gain, damping, dv[:, 0] if damping > 0.0
                       else None, dv[:, 1] if damping > 0.0 else None)
        np.add.at(acc[:, 0], i, fx)
        np.add.at(acc[:, 1], i, fy)
        np.add.at(acc[:, 0], j, -fx)  # j's push from i: the opposite (exact, also at d = 0)
        np.add.at(acc[:, 1], j, -fy)
    if include_target:
        tx = pos[:, 0] - tgt[0]
        ty = pos[:, 1] - tgt[1]
        t2 = tx * tx + ty * ty
        ids = np.arange(n)
        tw = t2 <= search_radius * search_radius
        n_coll += int(np.count_nonzero(tw & (t2 < collision_distance ** 2)))
        cand_i = np.concatenate([cand_i, ids[tw]])
        cand_j = np.concatenate([cand_j, np.full(int(tw.sum()), n)])
        cand_d2 = np.concatenate([cand_d2, t2[tw]])
        if safety_radius > 0 and gain > 0:
            tv = (vel - tvel[None, :]) if damping > 0.0 else None
            fx, fy = _push(tx, ty, t2, ids, np.full(n, n), safety_radius, gain, damping,
                           tv[:, 0] if tv is not None else None, tv[:, 1] if tv is not None else None)
            acc[:, 0] += fx
            acc[:, 1] += fy
    norm = np.hypot(acc[:, 0], acc[:, 1])
    over = norm > cap
    acc[over] *= (cap / norm[over])[:, None]
    if cand_d2.size:
        k = np.lexsort((cand_j, cand_i, cand_d2))[0]
        return float(np.sqrt(cand_d2[k])), (int(cand_i[k]), int(cand_j[k])), n_coll, acc
    return float("inf"), (-1, -1), n_coll, acc


def proximity_reference(pos, target, *, search_radius: float, collision_distance: float,
                        safety_radius: float = 0.0, gain: float = 0.0,
                        max_accel: float | None = None, include_target: bool = True,
                        damping: float = 0.0) -> dict:
    """One step's proximity of B members (the reference of :func:`.grid.proximity`).

    Parameters
    ----------
    pos : ndarray, shape (B, N, >= 2)
        Agent positions, m (columns 0, 1); with ``damping`` > 0 also velocities, m/s (columns
        2, 3).
    target : ndarray, shape (B, >= 2)
        Target positions, m (and, with damping, velocities in columns 2, 3).
    search_radius, collision_distance, safety_radius : float
        m (see the module docstring).
    gain, max_accel : float
        k and the cap on an agent's summed repulsion, m/s^2 (cap default: ``gain``).
    include_target : bool
        Whether the target is an obstacle (index N).
    damping : float
        c, 1/s: the damping of a close pair's relative velocity (module docstring).

    Returns
    -------
    dict
        ``min_distance`` (B,), ``pair`` (B, 2), ``n_collisions`` (B,), ``acc`` (B, N, 2).
    """
    pos = np.asarray(pos, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    cap = float(gain if max_accel is None else max_accel)
    n_b, n = pos.shape[0], pos.shape[1]
    res = {"min_distance": np.empty(n_b), "pair": np.empty((n_b, 2), dtype=np.int64),
           "n_collisions": np.empty(n_b, dtype=np.int64), "acc": np.empty((n_b, n, 2))}
    for b in range(n_b):
        d, pair, nc, acc = _member(pos[b, :, :2], target[b, :2], float(search_radius),
                                   float(collision_distance), float(safety_radius), float(gain),
                                   cap, include_target, float(damping),
                                   pos[b, :, 2:4] if damping > 0 else None,
                                   target[b, 2:4] if damping > 0 else None)
        res["min_distance"][b] = d
        res["pair"][b] = pair
        res["n_collisions"][b] = nc
        res["acc"][b] = acc
    return res


def brute_force_pairs(pos: np.ndarray, radius: float) -> set:
    """Every pair (i, j), i < j, with dx^2 + dy^2 <= radius^2, by the O(N^2) check (for tests)."""
    p = np.asarray(pos, dtype=np.float64)[:, :2]
    dx = p[:, None, 0] - p[None, :, 0]
    dy = p[:, None, 1] - p[None, :, 1]
    with np.errstate(over="ignore"):
        d2 = dx * dx + dy * dy
    i, j = np.nonzero(np.triu(d2 <= radius * radius, k=1))
    return set(zip(i.tolist(), j.tolist()))
