"""Pure NumPy/SciPy reference backend: the implicit discrete scheme, stage by stage.

The implicit scheme (``integration.scheme = "implicit"``) treats the set-valued ``sign`` and the
``sig^2`` terms by backward Euler and the smooth cascade terms explicitly (docs/model.md, "The discrete schemes").
It has no sub-steps: every outer step of length ``h = dt`` is

1. the target (2), explicit: ``T+ = T + h f_T(T)``;
2. the errors (18), (19), the surface (20) and the nominal input ``u_nom = e_a - w / r`` at step k;
3. the leader's sliding-mode controller (21) with ``sign(s)`` replaced by the projection
   ``zeta = clip(s~ / (h sigma), -1, 1)`` of the sliding variable ``s~`` it would have at k+1
   without the sign term (so the new ``s+ = s~ - h sigma zeta`` is exactly 0 when
   ``|s~| <= h sigma``), and the leader's new state;
4. the observers (9) and (16), 12 independent columns, each the inclusion
   ``o+ + h (g1 sig^2(z+) + g2 Sgn(z+)) ∋ w``, ``z+ = H o+ - a0 ref+``, with
   ``w = o + h drift(o)``; solved by sweeps of the closed-form one-follower update
   (:func:`local_inclusion_solve`): Jacobi or Gauss-Seidel by colours (:class:`ObserverSolver`);
5. the followers' controllers (21) like step 3, with the tracking error (19) at k+1 built from
   the NEW observers of step 4.

The exact definition both backends implement is the project's spec of the implicit scheme; this
module is written independently of the Taichi kernels. It reuses the stage functions of the
explicit reference (:mod:`ti_encircle.reference`) for the errors and the surface, which are the
same in both schemes.

Units: m, m/s, m/s^2, s.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from .problem import INTEGRAL, PHI, STATE_WIDTH, Problem
from .reference import (
    DRIFT_SOURCE,
    PROGRESS_EVERY,
    _check_finite,
    _Coefficients,
    finish_records,
    observer_errors,
    sliding_surface,
    target_derivative,
    tracking_errors,
)

__all__ = [
    "SOLVERS",
    "local_inclusion_solve",
    "colour_classes",
    "ObserverSolver",
    "project_sliding",
    "implicit_step",
    "run_implicit",
]

#: Observer solvers of the NumPy reference (the ``solver`` keyword of ``run_reference``).
SOLVERS = ("jacobi", "coloured")


# --------------------------------------------------------------------------------------------
# Step 4: the observer inclusion
# --------------------------------------------------------------------------------------------
def local_inclusion_solve(w, c, d, h_g1, h_g2):
    """Closed-form solution of one follower's inclusion, its neighbours held fixed.

    Solves ``o + h g1 z|z| + h g2 zeta = w`` with ``z = d o - c`` and ``zeta in Sgn(z)``
    (``zeta = sign(z)`` if ``z != 0``, any value in [-1, 1] if ``z = 0``), elementwise:

    ``q = w - c / d``, ``m = d (|q| - h g2)``; ``z = 0`` if ``m <= 0`` (the dead zone of the sign),
    else ``z = sign(q) 2 m / (1 + sqrt(1 + 4 d h g1 m))`` (the root of
    ``d h g1 z|z| + z = d (q - h g2 sign q)``, written so that ``g1 = 0`` is exact);
    then ``o = (z + c) / d``.

    Parameters
    ----------
    w : ndarray, shape (K, C)
        Explicit part ``o + h drift(o)`` of the observer step.
    c : ndarray, shape (K, C)
        ``sum_{j in nbrs(i)} o_j + a_i0 ref+``.
    d : ndarray, shape (K, 1)
        ``H_ii = deg_i + a_i0`` (> 0).
    h_g1, h_g2 : ndarray, shape (K, C)
        ``h * alpha`` (or gamma) and ``h * beta`` (or kappa) per column.

    Returns
    -------
    o, z : ndarray, shape (K, C)
        The new observer value and its residual ``z = d o - c`` (exactly 0 in the dead zone).
    """
    q = w - c / d
    m = np.maximum(d * (np.abs(q) - h_g2), 0.0)
    z = np.sign(q) * (2.0 * m / (1.0 + np.sqrt(1.0 + 4.0 * d * h_g1 * m)))
    return (z + c) / d, z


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
    change of any entry over one sweep is ``<= tol``, or after ``max_sweeps`` sweeps.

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
    """

    def __init__(self, indptr, indices, a0, gain_sig2, gain_sign, h, method, tol, max_sweeps):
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
        for sweep in range(1, self.max_sweeps + 1):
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


# --------------------------------------------------------------------------------------------
# Steps 1-5
# --------------------------------------------------------------------------------------------
def project_sliding(s_tilde: np.ndarray, h: float, sigma: np.ndarray) -> np.ndarray:
    """The implicit sign of (21): ``zeta = clip(s~ / (h sigma), -1, 1)``, componentwise.

    ``h sigma zeta`` is the projection of ``s~`` onto ``[-h sigma, h sigma]``, and ``zeta`` is the
    element of ``Sgn(s+)`` that solves ``s+ = s~ - h sigma zeta`` (backward Euler of
    ``ds/dt = -sigma sign(s)``): ``s+ = 0`` if ``|s~| <= h sigma``, else
    ``s+ = s~ - h sigma sign(s~)``.

    Parameters
    ----------
    s_tilde : ndarray, shape (K, 2)
        Sliding variable at k+1 with the sign term left out.
    h : float
        Step, s.
    sigma : ndarray, shape (K, 1)
        Reaching gains of (21).

    Returns
    -------
    ndarray, shape (K, 2)
    """
    return np.clip(s_tilde / (h * sigma), -1.0, 1.0)


def implicit_step(x: np.ndarray, target: np.ndarray, co: _Coefficients, solver: ObserverSolver,
                  h: float):
    """One outer step of the implicit scheme from ``(X, T)`` at t_k.

    Parameters
    ----------
    x : ndarray, shape (N, 20)
        State at step k (not modified).
    target : ndarray, shape (6,)
    co : _Coefficients
        Coefficients of the problem (see :mod:`ti_encircle.reference`).
    solver : ObserverSolver
        Built with the same step ``h``.
    h : float
        Step ``dt``, s.

    Returns
    -------
    x_new : ndarray, shape (N, 20)
    target_new : ndarray, shape (6,)
    info : dict
        ``u`` (N, 2) the input applied (21 with zeta), ``s`` (N, 2) the surface (20) at step k,
        ``s_tilde`` (N, 2) and ``zeta`` (N, 2) of steps 3 and 5, ``obs_w`` (M, 12) and
        ``ref_new`` (12,) of the observer inclusion, ``sweeps`` (int), ``change`` (float),
        ``converged`` (bool) of its solve.
    """
    r = co.r
    # 1. Target (2), explicit.
    target_new = target + h * target_derivative(target, r)
    # 2. Errors (18), (19), surface (20) and the nominal input at step k.
    e = tracking_errors(x, target, co.leader_offset6, co.cos6, co.sin6)
    integral = x[:, INTEGRAL : INTEGRAL + 2]
    s, w = sliding_surface(e, integral, co.k1, co.k2, co.k3)
    u_nom = e[:, 4:6] - w / r
    acc = x[:, 4:6]
    a_nom = acc + h * (-r * acc + r * u_nom)  # (4) without the sign term
    integral_new = integral + h * w
    x_new = np.empty_like(x)
    x_new[:, 0:4] = x[:, 0:4] + h * x[:, 2:6]  # (1), (3): p+ = p + h v, v+ = v + h a
    x_new[:, INTEGRAL : INTEGRAL + 2] = integral_new
    x_new[0, PHI:INTEGRAL] = x[0, PHI:INTEGRAL]  # the leader has no observers
    s_tilde = np.empty_like(s)
    # 3. Leader: (18) at k+1 without the sign term, implicit sign of (21).
    s_tilde[0] = (a_nom[0] - target_new[4:6]) + integral_new[0]
    zeta = np.empty_like(s)
    zeta[0] = project_sliding(s_tilde[0:1], h, co.sigma[0:1])[0]
    # 4. Observers (9), (16): explicit cascade w, implicit sig^2 and sign.
    obs = x[1:, PHI:INTEGRAL]
    obs_w = obs + h * (obs[:, DRIFT_SOURCE] * co.drift_coef)
    u = np.empty_like(s)
    u[0] = u_nom[0] - co.sigma_over_r[0] * zeta[0]
    x_new[0, 4:6] = acc[0] + h * (-r * acc[0] + r * u[0])  # (4)
    ref_new = np.concatenate((target_new, x_new[0, 0:6]))  # (10): T+ and the NEW leader state
    obs_new, sweeps, change, converged = solver.solve(obs_w, ref_new)
    x_new[1:, PHI:INTEGRAL] = obs_new
    # 5. Followers: (19) at k+1 with the new observers, implicit sign of (21).
    phi_a, psi_a = obs_new[:, 4:6], obs_new[:, 10:12]
    dv = psi_a - phi_a
    rot = co.cos6[:, 4:6] * dv + co.sin6[:, 4:6] * dv[:, ::-1]  # R (a^+ - phi_a+)
    s_tilde[1:] = (a_nom[1:] - phi_a - rot) + integral_new[1:]
    zeta[1:] = project_sliding(s_tilde[1:], h, co.sigma[1:])
    u[1:] = u_nom[1:] - co.sigma_over_r[1:] * zeta[1:]
    x_new[1:, 4:6] = acc[1:] + h * (-r * acc[1:] + r * u[1:])  # (4)
    info = {
        "u": u, "s": s, "s_tilde": s_tilde, "zeta": zeta, "obs_w": obs_w, "ref_new": ref_new,
        "sweeps": sweeps, "change": change, "converged": converged,
    }
    return x_new, target_new, info


# --------------------------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------------------------
def run_implicit(problem: Problem, progress: Callable[[int], None] | None = None,
                 solver: str = "coloured") -> dict:
    """Run the implicit scheme on a single (B = 1) problem; see ``run_reference``.

    The output has the layout of the explicit run. The recorded ``u`` is the input of steps 3
    and 5 (with zeta) at the recorded state; at the final state (k = n_steps) it comes from a
    step that is computed but not applied, and whose observer solve is not counted in the sweep
    statistics (they cover the ``n_steps`` advanced steps).

    Parameters
    ----------
    problem : Problem
    progress : callable, optional
    solver : {"jacobi", "coloured"}

    Returns
    -------
    dict
        As ``run_reference``; ``stats`` also holds ``sweeps_total``, ``sweeps_max`` (int),
        ``unconverged_steps`` (int, steps that stopped at ``implicit_max_sweeps`` above
        ``implicit_tol``) and ``unconverged_max_change`` (float, largest final sweep change of
        those, 0.0 if none); ``substeps_total = n_steps`` and ``substeps_max = 1``.
    """
    if problem.batch != 1 or problem.state0.shape[0] != 1:
        raise ValueError(f"the NumPy reference runs batch 1 only (got batch {problem.batch})")
    co = _Coefficients(problem)
    x = np.array(problem.state0[0], dtype=np.float64)
    target = np.array(problem.target0[0], dtype=np.float64)
    n_agents, m = x.shape[0], x.shape[0] - 1
    if x.shape[1] != STATE_WIDTH:
        raise ValueError(f"state0 has {x.shape[1]} columns, expected {STATE_WIDTH}")
    n_steps, dt, tol = int(problem.n_steps), float(problem.dt), float(problem.settle_tol)
    osolver = ObserverSolver(problem.indptr, problem.indices, co.a0, co.gain_sig2, co.gain_sign,
                             dt, solver, problem.implicit_tol, problem.implicit_max_sweeps)
    record_steps = np.asarray(problem.record_steps, dtype=np.int64)
    n_rec = len(record_steps)
    rec = {
        "target": np.empty((n_rec, 6)),
        "agents": np.empty((n_rec, n_agents, 6)),
        "u": np.empty((n_rec, n_agents, 2)),
        "s": np.empty((n_rec, n_agents, 2)),
        "target_obs_error": np.empty((n_rec, m)),
        "leader_obs_error": np.empty((n_rec, m)),
    }
    last_t = last_l = -1
    peak_u = 0.0
    sweeps_total = sweeps_max = unconverged = 0
    unconverged_change = 0.0
    rec_list = [int(v) for v in record_steps]
    ri = 0
    next_rec = rec_list[0] if rec_list else -1

    _check_finite(x, target, 0, dt, 0, 0, scheme="implicit")
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported by _check_finite
        for k in range(n_steps + 1):
            x_new, target_new, info = implicit_step(x, target, co, osolver, dt)
            u = info["u"]
            peak_u = max(peak_u, float(np.max(np.abs(u))))
            terr, lerr = observer_errors(x, np.concatenate((target, x[0, 0:6])))
            if m and terr.max() > tol:
                last_t = k
            if m and lerr.max() > tol:
                last_l = k
            while k == next_rec:
                for key, val in (("target", target), ("agents", x[:, 0:6]), ("u", u),
                                 ("s", info["s"]), ("target_obs_error", terr),
                                 ("leader_obs_error", lerr)):
                    rec[key][ri] = val
                ri += 1
                next_rec = rec_list[ri] if ri < n_rec else -1
            if k == n_steps:
                break
            sweeps_total += info["sweeps"]
            sweeps_max = max(sweeps_max, info["sweeps"])
            if not info["converged"]:
                unconverged += 1
                unconverged_change = max(unconverged_change, float(info["change"]))
            x, target = x_new, target_new
            _check_finite(x, target, k, dt, 1, 1, scheme="implicit")
            if progress is not None and (k + 1) % PROGRESS_EVERY == 0 and k + 1 < n_steps:
                progress(k + 1)
    finish_records(ri, record_steps, n_steps, progress)
    out = {"t": record_steps.astype(np.float64) * dt, **rec,
           "final_state": x, "final_target": target}
    out["stats"] = {
        "last_exceed_target": int(last_t),
        "last_exceed_leader": int(last_l),
        "peak_abs_u": float(peak_u),
        "substeps_total": int(n_steps),
        "substeps_max": int(min(1, n_steps)),
        "sweeps_total": int(sweeps_total),
        "sweeps_max": int(sweeps_max),
        "unconverged_steps": int(unconverged),
        "unconverged_max_change": float(unconverged_change),
    }
    return out
