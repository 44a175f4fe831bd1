"""One pair's avoidance term on the Taichi grid (issue #11, docs/collisions.md, "Avoidance").

Agent i's push from a point j (another agent, or the target) closer than d_s, m/s^2:

    f_ij = k (1 - d / d_s)^2 n  -  c (1 - d / d_s) ((v_i - v_j) . n) n,    n = (p_i - p_j) / d

the negative gradient of the potential U(d) = (k d_s / 3)(1 - d / d_s)^3 (C^2 at d_s: the push
and its derivative vanish there, bounded by k) plus a damping of the pair's relative velocity
along n (c = ``safety.damping``, 1/s; it vanishes at d_s too). The damping is what makes the push
work on a crowded start (docs/collisions.md, "What avoidance does"): without it the push enters
the third-order loop of (18)-(21) as a jerk and excites its slow, lightly damped mode. The pair
terms are equal and opposite (f_ji = -f_ij). :mod:`.numpy_pairs`
computes the same independently.

Importing this module compiles nothing and does not call ``ti.init``.
"""

import os

os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

import taichi as ti  # noqa: E402

__all__ = ["func_repulsion_pair", "func_pair_terms"]


@ti.func
def func_repulsion_pair(d2, ds, gain):
    """Magnitude of one pair's repulsion at squared distance d2 (m^2): k (1 - d / d_s)^2 for d < d_s.

    The negative gradient of the potential U(d) = (k d_s / 3) (1 - d / d_s)^3, which is C^2 at
    d_s: the force and its derivative vanish there; bounded by k (reached at d = 0).
    """
    mag = 0.0
    if d2 < ds * ds:
        w = 1.0 - ti.sqrt(d2) / ds
        mag = gain * w * w
    return mag


@ti.func
def func_pair_terms(xi, yi, xj, yj, dvx, dvy, i, j, ds, gain, damp):
    """(d2, fx, fy) of agent i against a point j: squared distance (m^2) and j's push on i (m/s^2).

    ``dvx, dvy`` = v_i - v_j (m/s), read only where ``damp`` (c, 1/s) > 0. Coincident points
    (d = 0) push along x, i away from j by index (the larger index to +x), so that two coincident
    agents separate and the pair's forces stay equal and opposite (no damping there: n is not
    defined).
    """
    dx = xi - xj
    dy = yi - yj
    d2 = dx * dx + dy * dy
    fx = 0.0
    fy = 0.0
    mag = func_repulsion_pair(d2, ds, gain)
    if mag > 0.0:
        if d2 > 0.0:
            d = ti.sqrt(d2)
            nx = dx / d
            ny = dy / d
            if damp > 0.0:
                mag -= damp * (1.0 - d / ds) * (dvx * nx + dvy * ny)
            fx = mag * nx
            fy = mag * ny
        else:
            fx = ti.select(i > j, mag, -mag)
    return d2, fx, fy
