"""The safety filter in the NumPy reference (``safety.method: cbf``), written apart from :mod:`.cbf`.

The same per-agent programme as the Taichi side (docs/collisions.md, "Safety filter (cbf)"),
found another way: the neighbours by SciPy's k-d tree (not the grid), the barrier's derivatives
by Leibniz's rule on the relative position's Taylor coefficients (not the written-out formula),
the polynomial's coefficients by :func:`numpy.poly`, and the programme by its KKT conditions
(an active set of at most two rows whose multipliers are non-negative and whose point is
feasible), not by the closest feasible candidate; an infeasible one's relaxation by a linear
programme (SciPy's HiGHS, its vertex polished exactly), not by bisection.
"""

from __future__ import annotations

from itertools import combinations
from math import comb

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import cKDTree

__all__ = ["Stage", "barrier_row", "solve_kkt", "box_rows", "least_relaxation"]

#: Relative tolerance of the feasibility and multiplier tests.
TOL = 1e-9


def barrier_row(dp, dv, da, r, ds, coef, share):
    """(a (2,), c): the row a . u_i >= c of h = |Dp|^2 - ds^2 of one pair.

    Parameters
    ----------
    dp, dv, da : ndarray, shape (2,)
        Relative position (m), velocity (m/s), acceleration (m/s^2), agent minus other.
    r : float
        Actuator constant of (1), 1/s: the relative jerk is -r Da + r (u_i - u_j).
    ds : float
        d_s, m.
    coef : ndarray, shape (4,)
        [1, c2, c1, c0] of the barrier's polynomial.
    share : float
        The agent's part of the constraint (0.5 a neighbour, 1 the target).
    """
    derivs = [dp, dv, da, -r * da]  # Dp and its time derivatives with no input
    h = [sum(comb(n, k) * float(np.dot(derivs[k], derivs[n - k])) for k in range(n + 1))
         for n in range(4)]
    h[0] -= ds * ds
    f = coef[0] * h[3] + coef[1] * h[2] + coef[2] * h[1] + coef[3] * h[0]
    g = 2.0 * r * np.asarray(dp, float)  # d h''' / d (u_i - u_j)
    norm = float(np.hypot(g[0], g[1]))
    if norm == 0.0:
        return np.array([1.0, 0.0]), -share * f / (1e-12 * 2.0 * r * ds)
    return g / norm, -share * f / norm


def box_rows(amax: float):
    """The rows of |u_x|, |u_y| <= amax, (4, 2) and (4,)."""
    return np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]), np.full(4, -amax)


def solve_kkt(a: np.ndarray, c: np.ndarray, u0: np.ndarray):
    """min |u - u0|^2 s.t. a u >= c (a (R, 2), c (R,)): the point u (2,) or None (infeasible),
    from the KKT conditions over active sets of at most two rows."""
    tol = TOL * (1.0 + np.abs(c))

    def feasible(u):
        return bool(np.all(a @ u >= c - tol))

    if feasible(u0):
        return u0.copy()
    nr = len(c)
    for k in range(nr):
        lam = (c[k] - a[k] @ u0) / (a[k] @ a[k])
        if lam > 0.0:
            u = u0 + lam * a[k]
            if feasible(u):
                return u
    for k in range(nr):
        for m in range(k + 1, nr):
            s = np.array([a[k], a[m]])
            if abs(np.linalg.det(s)) <= 1e-12:
                continue
            u = np.linalg.solve(s, np.array([c[k], c[m]]))
            lam = np.linalg.solve(s @ s.T, s @ (u - u0))  # u - u0 = s^T lam
            if np.all(lam >= -TOL * (1.0 + np.abs(lam).max())) and feasible(u):
                return u
    return None


def least_relaxation(a: np.ndarray, c: np.ndarray, amax: float) -> float:
    """The least delta >= 0 with a u >= c - delta feasible for some |u_x|, |u_y| <= amax, m/s^2.

    The linear programme min delta over (u, delta) (SciPy's HiGHS, accurate to its tolerance,
    about 1e-7), then polished: the vertex of three of its nearly active constraints (rows, with
    delta, or box sides) that is feasible with the least delta, solved exactly."""
    res = linprog([0.0, 0.0, 1.0], A_ub=-np.column_stack([a, np.ones(len(c))]), b_ub=-c,
                  bounds=[(-amax, amax), (-amax, amax), (0.0, None)], method="highs")
    x = res.x
    ba, bc = box_rows(amax)
    g = np.vstack([np.column_stack([a, np.ones(len(c))]), np.column_stack([ba, np.zeros(4)])])
    rhs = np.concatenate([c, bc])
    near = np.flatnonzero(np.abs(g @ x - rhs) <= 1e-6 * (1.0 + np.abs(rhs)))
    best = float(x[2])
    for trio in combinations(near, 3):
        m = g[list(trio)]
        if abs(np.linalg.det(m)) <= 1e-12:
            continue
        y = np.linalg.solve(m, rhs[list(trio)])
        if y[2] >= 0.0 and np.all(g @ y >= rhs - TOL * (1.0 + np.abs(rhs))) and y[2] <= best:
            best = float(y[2])
    return best


class Stage:
    """The filter's NumPy stage (B = 1): ``filter_input`` (after the feed-forward),
    ``integral_rate`` (held while the filter changes u_i), ``raw_fields`` (the counts).

    Parameters
    ----------
    problem : Problem
        With ``problem.features["cbf"]`` (:class:`.cbf_config.CbfSpec`).
    """

    def __init__(self, problem):
        sp = problem.features["cbf"]
        self.spec = sp
        self.coef = np.poly(-np.asarray(sp.rates, float))  # (s + g1)(s + g2)(s + g3)
        self.du = None
        self.infeasible = 0
        self.max_relaxation = 0.0

    def _rows(self, x, target, i, tree):
        """Agent i's rows: the target's first (where sensed), then the nearest sensed agents'."""
        sp = self.spec
        p, r2 = x[:, 0:6], sp.sensing_radius ** 2
        rows = []
        if sp.include_target:
            dt2 = (p[i, 0] - target[0]) ** 2 + (p[i, 1] - target[1]) ** 2
            if dt2 < r2:
                rows.append(barrier_row(p[i, 0:2] - target[0:2], p[i, 2:4] - target[2:4],
                                        p[i, 4:6] - target[4:6], sp.r, sp.radius, self.coef,
                                        1.0))
        near = [j for j in tree.query_ball_point(p[i, 0:2], sp.sensing_radius) if j != i]
        d2 = [(p[i, 0] - p[j, 0]) ** 2 + (p[i, 1] - p[j, 1]) ** 2 for j in near]
        keep = sorted((dd, j) for dd, j in zip(d2, near) if dd < r2)[:sp.max_neighbours]
        rows += [barrier_row(p[i, 0:2] - p[j, 0:2], p[i, 2:4] - p[j, 2:4], p[i, 4:6] - p[j, 4:6],
                             sp.r, sp.radius, self.coef,
                             1.0 if (j == 0 and sp.leader_priority) else 0.5) for _, j in keep]
        if not rows:
            return np.zeros((0, 2)), np.zeros(0)
        return np.array([a for a, _ in rows]), np.array([c for _, c in rows])

    def filter_input(self, x: np.ndarray, target: np.ndarray, t: float, u: np.ndarray):
        """The filtered inputs (N, 2), m/s^2, of the evaluation's state ``x`` (N, 20); where
        infeasible, every row relaxed by :func:`least_relaxation`."""
        sp = self.spec
        tree = cKDTree(x[:, 0:2])
        out = np.empty_like(u)
        inf_any = False
        ba, bc = box_rows(sp.max_accel)
        for i in range(x.shape[0]):
            if i == 0 and sp.leader_priority:  # the leader's input (21) as it is
                out[i] = u[i]
                continue
            a, c = self._rows(x, target, i, tree)
            sol = solve_kkt(np.vstack([a, ba]), np.concatenate([c, bc]), u[i])
            if sol is None:  # every row relaxed by the least shift feasible within the box
                inf_any = True
                delta = least_relaxation(a, c, sp.max_accel)
                self.max_relaxation = max(self.max_relaxation, delta)
                for eps in (1e-12, 1e-9, 1e-6):  # the vertex itself may miss by rounding
                    shift = delta * (1.0 + eps) + 1e-300
                    sol = solve_kkt(np.vstack([a, ba]), np.concatenate([c - shift, bc]), u[i])
                    if sol is not None:
                        break
            out[i] = sol
        self.infeasible += int(inf_any)
        self.du = out - u
        return out

    def integral_rate(self, w: np.ndarray) -> np.ndarray:
        """The rate of the integral of (20), zero where the filter changed u_i (``hold``)."""
        if not self.spec.hold_integral or self.du is None:
            return w
        return np.where(np.any(self.du != 0.0, axis=1)[:, None], 0.0, w)

    def raw_fields(self) -> dict:
        """``safety_filter``: (1, 2), the infeasible evaluations and the largest relaxation."""
        return {"safety_filter": np.array([[self.infeasible, self.max_relaxation]], float)}
