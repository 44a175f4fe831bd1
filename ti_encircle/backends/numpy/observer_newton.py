"""A damped semismooth Newton step for the NumPy reference's implicit observer solve (issue 28).

The sweeps of :class:`.observer_solve.ObserverSolver` converge at the rate
``1 - lambda_min(H) / max H_ii``: on a ring pinned once (lambda_min ~ 1 / M^2) a step needs
O(M^2) sweeps, and a ring of 1,000 followers hit the 1,000-sweep cap at every step. Where the
sweeps have not converged after :data:`NEWTON_AFTER_SWEEPS`, the solver alternates one Newton step
(this module) with one sweep, which also tests convergence, as the Taichi engine's ``newton_cg``
does; the linear systems are solved here by a sparse direct factorisation (SuperLU), not by CG,
so the two backends share only the equation.

The step. Write ``T(o)`` for every follower's closed-form update with its neighbours held
(:func:`.inclusion.local_inclusion_solve`, all followers at once, i.e. a Jacobi pass) and
``z^_i`` for its local root. The solution is the fixed point ``o = T(o)``. Linearising each row at
its local root: a dead row (``z^_i = 0``) keeps ``(H o)_i = a_i0 ref+``; a live row becomes
``(H o)_i + D_i o_i = a_i0 ref+ + z^_i + D_i (w_i - h F(z^_i))`` with
``D_i = 1 / (2 h g1 |z^_i|)`` (capped at :data:`D_MAX`) and ``F(z) = g1 z|z| + g2 sign(z)``, so the
system ``(H + D) o = rhs`` is symmetric positive definite. A column whose fixed-point residual
``max |T(o) - o|`` did not shrink takes half the step, up to :data:`MAX_HALVINGS` times.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from .inclusion import local_inclusion_solve

__all__ = ["NEWTON_AFTER_SWEEPS", "NEWTON_MAX_STEPS", "D_MAX", "MAX_HALVINGS", "NewtonStep"]

#: Sweeps of a step before its first Newton step. Every step of the paper scenario converges
#: within 58 sweeps, so runs whose sweeps converge in time are unchanged, bit for bit.
NEWTON_AFTER_SWEEPS = 100
#: The most Newton steps in one implicit step (the sweeps go on alone after that).
NEWTON_MAX_STEPS = 100
#: Cap of D_i (the Taichi engine's too): with a huge D_i the row's step is its own update.
D_MAX = 1.0e12
#: Halvings of a Newton step that does not shrink the fixed-point residual.
MAX_HALVINGS = 6


class NewtonStep:
    """Newton steps on the observer inclusion ``o + h (g1 sig^2(H o - a0 ref) + g2 Sgn(.)) ∋ w``.

    Parameters
    ----------
    indptr, indices : ndarray of int
        CSR rows of the follower adjacency.
    a0 : ndarray, shape (M,)
        Pinning gains.
    gain_sig2, gain_sign : ndarray, shape (M, C)
        ``g1`` and ``g2`` per column.
    h : float
        Step, s.
    """

    def __init__(self, indptr, indices, a0, gain_sig2, gain_sign, h):
        m = len(a0)
        indptr = np.asarray(indptr, np.int64)
        self.adj = sp.csr_matrix((np.ones(len(indices)), np.asarray(indices, np.int64), indptr),
                                 shape=(m, m))
        self.a0 = np.asarray(a0, np.float64)
        self.d = np.diff(indptr).astype(np.float64) + self.a0
        self.h_matrix = (sp.diags(self.d) - self.adj).tocsc()
        self.h = float(h)
        self.g1 = np.asarray(gain_sig2, np.float64)
        self.g2 = np.asarray(gain_sign, np.float64)
        self.steps = 0  # Newton steps taken over the run

    def update(self, o, w, ref, cols):
        """The Jacobi pass ``T(o)``, the local roots z^ and ``c = A o + a0 ref``, each (M, K)."""
        c = self.adj @ o + self.a0[:, None] * ref[None, :]
        new, z = local_inclusion_solve(w, c, self.d[:, None], self.h * self.g1[:, cols],
                                       self.h * self.g2[:, cols])
        return new, z

    def step(self, o: np.ndarray, w: np.ndarray, ref: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """One damped Newton step from ``o`` on the columns ``cols`` (see the module docstring).

        Parameters
        ----------
        o, w : ndarray, shape (M, K)
            Current values and the explicit part of the columns ``cols``.
        ref : ndarray, shape (K,)
            ``ref+`` of those columns.
        cols : ndarray of int, shape (K,)
            Which of the C gain columns they are.

        Returns
        -------
        ndarray, shape (M, K)
            The new values (``o`` itself where a column needed no step).
        """
        self.steps += 1
        t_o, zl = self.update(o, w, ref, cols)
        merit0 = np.abs(t_o - o).max(axis=0)
        g1, g2 = self.g1[:, cols], self.g2[:, cols]
        live = zl != 0.0
        with np.errstate(divide="ignore"):
            dd = np.where(live, np.minimum(D_MAX, 1.0 / (2.0 * self.h * g1 * np.abs(zl))), 0.0)
        fz = g1 * zl * np.abs(zl) + g2 * np.sign(zl)
        rhs = self.a0[:, None] * ref[None, :] + np.where(live, zl + dd * (w - self.h * fz), 0.0)
        new = np.array(o, dtype=np.float64)
        for k in range(o.shape[1]):
            if merit0[k] == 0.0:
                continue  # already the fixed point
            a = (self.h_matrix + sp.diags(dd[:, k])).tocsc()
            new[:, k] = sla.splu(a, permc_spec="MMD_AT_PLUS_A").solve(rhs[:, k])
        delta = new - o
        for _ in range(MAX_HALVINGS):
            t_new, _ = self.update(new, w, ref, cols)
            back = (np.abs(t_new - new).max(axis=0) >= merit0) & (merit0 > 0.0)
            if not back.any():
                break
            delta[:, back] *= 0.5
            new[:, back] = o[:, back] + delta[:, back]
        return new
