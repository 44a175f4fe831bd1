"""The implicit observer step of the NumPy reference: the inclusion of (9) and (16), solved.

Every observer column is the inclusion ``o+ + h (g1 sig^2(z+) + g2 Sgn(z+)) ∋ w``,
``z+ = H o+ - a0 ref+``, over the M followers at once; :class:`ObserverSolver` solves it by sweeps of
the closed-form one-follower update (:func:`~.inclusion.local_inclusion_solve`): Jacobi, or Gauss-Seidel by
colour classes (:func:`colour_classes`). Written independently of the Taichi solver
(:mod:`ti_encircle.backends.taichi.observer_solve`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from .inclusion import local_inclusion_solve
from .observer_newton import NEWTON_AFTER_SWEEPS, NEWTON_MAX_STEPS, NewtonStep

__all__ = ["SOLVERS", "colour_classes", "ObserverSolver"]

#: Observer solvers of the NumPy reference (the ``solver`` keyword of ``run_reference``).
SOLVERS = ("jacobi", "coloured")


# --------------------------------------------------------------------------------------------
# Step 4: the observer inclusion (one follower's local solve: .inclusion)
# --------------------------------------------------------------------------------------------
def colour_classes(indptr: np.ndarray, indices: np.ndarray) -> list[np.ndarray]:
    """A greedy colouring of the follower graph, as index sets (no two neighbours share one).

    Uses ``networkx.greedy_color`` (strategy ``largest_first``) on the graph rebuilt from the CSR
    rows; colour classes are returned in colour order, each sorted by follower.

    Parameters
    ----------
    indptr, indices : ndarray of int, shapes (M+1,), (nnz,)
        CSR rows of the follower adjacency, 0-based.

    Returns
    -------
    list of ndarray of int64
        One array of 0-based follower indices per colour.
    """
    import networkx as nx

    m = len(indptr) - 1
    g = nx.Graph()
    g.add_nodes_from(range(m))
    rows = np.repeat(np.arange(m), np.diff(np.asarray(indptr, np.int64)))
    g.add_edges_from(zip(rows.tolist(), np.asarray(indices, np.int64).tolist()))
    colour = nx.greedy_color(g, strategy="largest_first")
    col = np.array([colour[i] for i in range(m)], dtype=np.int64)
    return [np.flatnonzero(col == k) for k in range(int(col.max()) + 1 if m else 0)]


class ObserverSolver:
    """Sweeps of :func:`local_inclusion_solve` for the observer inclusion of step 4.

    ``method = "jacobi"`` updates every follower at once from the previous sweep;
    ``method = "coloured"`` updates one colour class of :func:`colour_classes` at a time, in
    place (Gauss-Seidel by colours: a class has no internal edges, so its update is exact
    Gauss-Seidel for its members). A solve starts from ``o+ = w`` and stops when the largest
    change of any entry over one sweep is ``<= tol``, or after ``max_sweeps`` sweeps. With
    ``newton`` (the default), a step whose sweeps have not converged after
    :data:`.observer_newton.NEWTON_AFTER_SWEEPS` puts a damped semismooth Newton step
    (:class:`.observer_newton.NewtonStep`, sparse direct solves) before each further sweep, so
    that a long ring pinned once converges in a few steps where the sweeps alone need O(M^2).

    Parameters
    ----------
    indptr, indices : ndarray of int
        CSR rows of the follower adjacency.
    a0 : ndarray, shape (M,)
        Pinning gains.
    gain_sig2, gain_sign : ndarray, shape (M, C)
        ``g1`` (alpha, gamma) and ``g2`` (beta, kappa) per column.
    h : float
        Step, s.
    method : {"jacobi", "coloured"}
    tol : float
        Stopping tolerance on the sweep change (m, m/s, m/s^2).
    max_sweeps : int
    newton : bool, default True
        Newton steps after the first sweeps (issue 28); False: the sweeps alone.
    """

    def __init__(self, indptr, indices, a0, gain_sig2, gain_sign, h, method, tol, max_sweeps,
                 newton: bool = True):
        if method not in SOLVERS:
            raise ValueError(f"unknown implicit observer solver {method!r}; use one of {SOLVERS}")
        if int(max_sweeps) < 1:
            raise ValueError(f"implicit_max_sweeps must be >= 1 (got {max_sweeps})")
        m = len(a0)
        indptr = np.asarray(indptr, np.int64)
        adj = sp.csr_matrix((np.ones(len(indices)), np.asarray(indices, np.int64), indptr),
                            shape=(m, m))
        a0 = np.asarray(a0, np.float64)
        d = np.diff(indptr).astype(np.float64) + a0
        if m and np.any(d <= 0):
            bad = int(np.flatnonzero(d <= 0)[0]) + 1
            raise ValueError(f"follower {bad} has no neighbour and is not pinned (H_ii = 0)")
        self.method, self.tol, self.max_sweeps = method, float(tol), int(max_sweeps)
        self.a0 = a0
        h_g1, h_g2 = h * np.asarray(gain_sig2), h * np.asarray(gain_sign)
        self.h_g2 = h_g2
        self.newton = NewtonStep(indptr, indices, a0, gain_sig2, gain_sign, h) if newton and m else None
        groups = [np.arange(m)] if method == "jacobi" else colour_classes(indptr, indices)
        #: per block: (rows, adjacency rows, a0 (K,1), d (K,1), h g1, h g2)
        self.blocks = [
            (g, adj[g], a0[g, None], d[g, None], h_g1[g], h_g2[g]) for g in groups if len(g)
        ]

    @property
    def n_colours(self) -> int:
        """Number of blocks updated one after the other in a sweep (1 for Jacobi)."""
        return len(self.blocks)

    def solve(self, w: np.ndarray, ref: np.ndarray):
        """Solve ``o + h (g1 sig^2(H o - a0 ref) + g2 Sgn(H o - a0 ref)) ∋ w`` by sweeps.

        Parameters
        ----------
        w : ndarray, shape (M, C)
            Explicit part ``o + h drift(o)``; also the warm start.
        ref : ndarray, shape (C,)
            ``ref+`` per column.

        Returns
        -------
        o : ndarray, shape (M, C)
        sweeps : int
            Sweeps done (the last one is the one whose change met the tolerance, if any).
        change : float
            Largest change of any entry over the last sweep.
        converged : bool
            ``change <= tol``.
        """
        o = np.array(w, dtype=np.float64)
        if o.size == 0:
            return o, 0, 0.0, True
        # A column whose consensus o = ref+ (z+ = 0 for every follower) satisfies every
        # inclusion, |ref+ - w_i| <= h g2_i, has it as its unique solution: no sweeps needed.
        settled = np.all(np.abs(ref[None, :] - w) <= self.h_g2, axis=0)
        o[:, settled] = ref[settled]
        cols = np.flatnonzero(~settled)
        if cols.size == 0:
            return o, 0, 0.0, True
        ref = ref[cols]
        w = w[:, cols]
        full, o = o, o[:, cols]
        blocks = [(g, a, a0g * ref, d, g1[:, cols], g2[:, cols], w[g])
                  for g, a, a0g, d, g1, g2 in self.blocks]
        jacobi = self.method == "jacobi"
        change = math.inf
        newton_steps = 0
        for sweep in range(1, self.max_sweeps + 1):
            if (self.newton is not None and sweep > NEWTON_AFTER_SWEEPS
                    and newton_steps < NEWTON_MAX_STEPS):  # the sweeps are slow here: Newton
                o = self.newton.step(o, w, ref, cols)
                newton_steps += 1
            change = 0.0
            for g, a, a0ref, d, g1, g2, wg in blocks:
                c = a @ o + a0ref  # sum_{j in nbrs(i)} o_j + a_i0 ref+
                new, _ = local_inclusion_solve(wg, c, d, g1, g2)
                if jacobi:
                    change = float(np.abs(new - o).max())
                    o = new
                else:
                    change = max(change, float(np.abs(new - o[g]).max()))
                    o[g] = new
            if change <= self.tol:
                full[:, cols] = o
                return full, sweep, change, True
            if not math.isfinite(change):
                break
        full[:, cols] = o
        return full, sweep, change, False
