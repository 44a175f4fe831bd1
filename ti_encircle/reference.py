"""Pure NumPy/SciPy reference backend: the explicit discrete scheme, stage by stage.

This module is an independent implementation of the explicit scheme that the Taichi engine also
implements (``integration.scheme = "explicit"``). It shares the engine's inputs (a
:class:`~ti_encircle.problem.Problem`) but none of its step code, so the two can check each other.
It is vectorised over agents: the neighbour sums of the observers (9) and (16) are one
``scipy.sparse`` CSR product per evaluation, ``Z = H @ O - a0[:, None] * ref``, with
``H = L + diag(a0)`` the follower Laplacian plus pinning and ``O`` the (M, 12) block of both
observers (6 columns each: levels p, v, a times coordinates x, y).

Notation (docs/model.md): agent 0 is the leader, rows 1..M of the state the followers, N = M + 1.
Column layouts are those of :mod:`ti_encircle.problem`: a state row is
``(p, v, a, phi_p, phi_v, phi_a, p_hat, v_hat, a_hat, I)``, every entry a 2-vector (x, y).

The scheme (explicit), per outer step k of length ``dt``:

1. evaluate ``f(X_k, T_k)`` (stages below); the stiffness ``rho`` gives the number of sub-steps
   ``n_k = max(1, ceil(dt * rho / substep_limit))`` (error if ``n_k > max_substeps``);
2. take ``n_k`` explicit Euler sub-steps of ``h = dt / n_k``, every derivative taken from the state
   at the start of the sub-step, all states advanced together; ``rho`` is not re-checked;
3. after each sub-step any non-finite entry raises :class:`~ti_encircle.errors.SimulationError`.

Recording happens at the outer steps in ``problem.record_steps`` before step k is advanced; the
final state (k = n_steps) is evaluated but not advanced.

The implicit scheme (``problem.scheme = "implicit"``: backward Euler on the sign and sig^2 terms,
no sub-steps) lives in :mod:`ti_encircle.reference_implicit`; :func:`run_reference` dispatches to
it.

Units: m, m/s, m/s^2, s.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from .errors import SimulationError
from .problem import (
    ALPHA,
    BETA,
    COS,
    GAMMA,
    INTEGRAL,
    K1,
    K2,
    K3,
    KAPPA,
    PHI,
    PSI,
    SIGMA,
    SIN,
    STATE_COLUMNS,
    STATE_WIDTH,
    Problem,
)

__all__ = [
    "pinning_matrix",
    "drift_coefficients",
    "observer_residuals",
    "observer_stiffness",
    "observer_derivatives",
    "tracking_errors",
    "sliding_surface",
    "control_law",
    "agent_derivatives",
    "target_derivative",
    "observer_errors",
    "evaluate",
    "run_reference",
    "PROGRESS_EVERY",
]

#: ``progress(steps_done)`` is called every this many outer steps (and once at the end).
PROGRESS_EVERY = 5000

_TARGET_COLUMNS = ("p[x]", "p[y]", "v[x]", "v[y]", "a[x]", "a[y]")

#: Observer column whose value drives each observer column linearly in (9) and (16):
#: phi_p <- phi_v, phi_v <- phi_a, phi_a <- phi_a (times -r); the same for the leader observer.
DRIFT_SOURCE = np.array([2, 3, 4, 5, 4, 5, 8, 9, 10, 11, 10, 11])
#: Swaps x and y of every 2-vector in a 6-column block (for the rotation of (19)).
SWAP_XY = np.array([1, 0, 3, 2, 5, 4])


# --------------------------------------------------------------------------------------------
# Graph
# --------------------------------------------------------------------------------------------
def pinning_matrix(indptr: np.ndarray, indices: np.ndarray, a0: np.ndarray) -> sp.csr_matrix:
    """The follower Laplacian plus pinning, ``H = L + diag(a0)`` (Lemma 2.1).

    Parameters
    ----------
    indptr, indices : ndarray of int, shapes (M+1,), (nnz,)
        CSR rows of the (unweighted, symmetric) follower adjacency ``a_ij``, 0-based.
    a0 : ndarray, shape (M,)
        Pinning gains ``a_i0``.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (M, M)
        ``H_ii = deg_i + a_i0``, ``H_ij = -a_ij``.
    """
    m = len(a0)
    adj = sp.csr_matrix(
        (np.ones(len(indices)), np.asarray(indices, np.int64), np.asarray(indptr, np.int64)),
        shape=(m, m),
    )
    degree = np.diff(np.asarray(indptr, np.int64)).astype(np.float64)
    h = (sp.diags(degree + np.asarray(a0, np.float64)) - adj).tocsr()
    h.sum_duplicates()
    h.sort_indices()
    return h


# --------------------------------------------------------------------------------------------
# Stages of f(X, T)
# --------------------------------------------------------------------------------------------
def observer_residuals(h: sp.csr_matrix, a0: np.ndarray, obs: np.ndarray, ref: np.ndarray):
    """Neighbour sums inside sig^2 and sign of the observers, (9) and (16) with erratum 1.

    ``z_i = sum_j a_ij (o_i - o_j) + a_i0 (o_i - ref) = (H o)_i - a_i0 ref``, all columns at once.

    Parameters
    ----------
    h : scipy.sparse.csr_matrix, shape (M, M)
        ``L + diag(a0)``, see :func:`pinning_matrix`.
    a0 : ndarray, shape (M,)
        Pinning gains.
    obs : ndarray, shape (M, C)
        Observer states of all followers (C = 12: target observer phi then leader observer psi).
    ref : ndarray, shape (C,)
        What the pinned followers compare with: ``(x_T, x_0[0:6])`` for C = 12, (10).

    Returns
    -------
    ndarray, shape (M, C)
    """
    return h @ obs - a0[:, None] * ref


def observer_stiffness(z: np.ndarray, gain2: np.ndarray, row_abs_sum_max: float) -> float:
    """Stiffness ``rho`` of the sub-step rule: ``max_i sum_j |H_ij| * max 2 (alpha, gamma) |z|``.

    ``2 alpha |z|`` is the derivative of ``alpha sig^2(z)``; times the Gershgorin bound of H it
    bounds the spectral radius of the observers' Jacobian.

    Parameters
    ----------
    z : ndarray, shape (M, 12)
        Observer residuals, see :func:`observer_residuals`.
    gain2 : ndarray, shape (M, 12)
        ``2 alpha`` (columns 0..5) and ``2 gamma`` (columns 6..11), per level repeated over x, y.
    row_abs_sum_max : float
        ``max_i (2 deg_i + a_i0)``.

    Returns
    -------
    float
        rho, 1/s.
    """
    if z.size == 0:
        return 0.0
    return row_abs_sum_max * float(np.max(gain2 * np.abs(z)))


def observer_derivatives(
    obs: np.ndarray,
    z: np.ndarray,
    gain_sig2: np.ndarray,
    gain_sign: np.ndarray,
    drift_coef: np.ndarray,
) -> np.ndarray:
    """Right-hand sides of the target observer (9) and the leader observer (16).

    Per level (2-vectors): ``d phi_p = phi_v - alpha_p sig^2(z_p) - beta_p sign(z_p)``,
    ``d phi_v = phi_a - ...``, ``d phi_a = -r phi_a - ...``; the leader observer the same with
    gamma, kappa and ``d a_hat = leader_r_sign * r * a_hat - ...`` (docs/model.md erratum 2:
    ``leader_r_sign = -1`` is the corrected form, +1 the printed ``+r``).

    Parameters
    ----------
    obs : ndarray, shape (M, 12)
        ``(phi_p, phi_v, phi_a, p_hat, v_hat, a_hat)`` of every follower.
    z : ndarray, shape (M, 12)
        Residuals from :func:`observer_residuals`.
    gain_sig2, gain_sign : ndarray, shape (M, 12)
        ``(alpha, gamma)`` and ``(beta, kappa)`` per column (levels repeated over x, y).
    drift_coef : ndarray, shape (12,)
        Coefficients of the linear drift ``obs[:, DRIFT_SOURCE]``:
        ``(1, 1, 1, 1, -r, -r, 1, 1, 1, 1, leader_r_sign * r, leader_r_sign * r)``,
        see :func:`drift_coefficients`.

    Returns
    -------
    ndarray, shape (M, 12)
    """
    drift = obs[:, DRIFT_SOURCE] * drift_coef  # (phi_v, phi_a, -r phi_a, v^, a^, -/+ r a^)
    # sig^2(z) = |z|^2 sign(z) = z |z|
    return drift - gain_sig2 * (z * np.abs(z)) - gain_sign * np.sign(z)


def drift_coefficients(r: float, leader_r_sign: float) -> np.ndarray:
    """The drift coefficients of (9) and (16) per observer column, shape (12,).

    Parameters
    ----------
    r : float
        Actuator constant, 1/s.
    leader_r_sign : float
        -1 (corrected (16), docs/model.md erratum 2) or +1 (printed ``+r``).
    """
    lr = leader_r_sign * r
    return np.array([1.0, 1.0, 1.0, 1.0, -r, -r, 1.0, 1.0, 1.0, 1.0, lr, lr])


def tracking_errors(
    x: np.ndarray,
    target: np.ndarray,
    leader_offset6: np.ndarray,
    cos6: np.ndarray,
    sin6: np.ndarray,
) -> np.ndarray:
    """Tracking errors of the leader (18) and the followers (19).

    Leader: ``e_p = p_0 - p_T - l (cos theta0, sin theta0)``, ``e_v = v_0 - v_T``,
    ``e_a = a_0 - a_T``. Follower i: ``e_l = x_l - phi_l - R_i (psi_l - phi_l)`` for l = p, v, a
    with ``R_i = [[c, -s], [s, c]]`` the rotation by ``2 pi i / N`` (erratum 5), applied as
    ``R d = cos6 * d + sin6 * d[:, SWAP_XY]``.

    Parameters
    ----------
    x : ndarray, shape (N, 20)
        Full state (agent, observers, integrals).
    target : ndarray, shape (6,)
        Target state ``(p_T, v_T, a_T)``.
    leader_offset6 : ndarray, shape (6,)
        ``(l cos theta0, l sin theta0, 0, 0, 0, 0)``, m.
    cos6, sin6 : ndarray, shape (M, 6)
        ``cos(2 pi i / N)`` in every column; ``sin(2 pi i / N)`` with signs ``(-, +, -, +, -, +)``.

    Returns
    -------
    ndarray, shape (N, 6)
        ``(e_p, e_v, e_a)`` per agent.
    """
    e = np.empty((x.shape[0], 6))
    e[0] = (x[0, 0:6] - target) - leader_offset6  # (18)
    phi = x[1:, PHI:PSI]
    d = x[1:, PSI:INTEGRAL] - phi  # psi_l - phi_l, levels p, v, a
    e[1:] = (x[1:, 0:6] - phi) - (cos6 * d + sin6 * d[:, SWAP_XY])  # (19)
    return e


def sliding_surface(e: np.ndarray, integral: np.ndarray, k1, k2, k3):
    """The integral sliding surface (20) and its integrand.

    ``w = k3 e_a + k2 e_v + k1 e_p`` (so ``dI/dt = w``) and ``s = e_a + I``.

    Parameters
    ----------
    e : ndarray, shape (N, 6)
        Tracking errors ``(e_p, e_v, e_a)``.
    integral : ndarray, shape (N, 2)
        ``I = int_0^t w``.
    k1, k2, k3 : ndarray, shape (N, 1)
        Gains of (20).

    Returns
    -------
    s, w : ndarray, shape (N, 2)
    """
    w = k3 * e[:, 4:6] + k2 * e[:, 2:4] + k1 * e[:, 0:2]
    return e[:, 4:6] + integral, w


def control_law(e: np.ndarray, w: np.ndarray, s: np.ndarray, r: float, sigma_over_r: np.ndarray):
    """The sliding-mode controller (21): ``u = e_a - w / r - (sigma / r) sign(s)``.

    Parameters
    ----------
    e : ndarray, shape (N, 6)
    w, s : ndarray, shape (N, 2)
        From :func:`sliding_surface`.
    r : float
        Actuator constant, 1/s.
    sigma_over_r : ndarray, shape (N, 1)
        Reaching gains divided by r, ``sigma / r``.

    Returns
    -------
    ndarray, shape (N, 2)
        Input u, m/s^2.
    """
    return e[:, 4:6] - w / r - sigma_over_r * np.sign(s)


def agent_derivatives(x: np.ndarray, u: np.ndarray, r: float, out: np.ndarray) -> None:
    """Quadrotor model (1), (3), (4): ``dp = v``, ``dv = a``, ``da = -r a + r u``.

    Parameters
    ----------
    x : ndarray, shape (N, 20)
    u : ndarray, shape (N, 2)
    r : float
    out : ndarray, shape (N, 20)
        Columns 0..5 are written.
    """
    out[:, 0:4] = x[:, 2:6]
    out[:, 4:6] = -r * x[:, 4:6] + r * u


def target_derivative(target: np.ndarray, r: float) -> np.ndarray:
    """Target model (2), no input: ``dp_T = v_T``, ``dv_T = a_T``, ``da_T = -r a_T``.

    Parameters
    ----------
    target : ndarray, shape (6,)
    r : float

    Returns
    -------
    ndarray, shape (6,)
    """
    d = np.empty(6)
    d[0:4] = target[2:6]
    d[4:6] = -r * target[4:6]
    return d


def observer_errors(x: np.ndarray, ref: np.ndarray):
    """Observer errors of every follower: ``max over levels l of ||o_l - ref_l||_2``.

    Parameters
    ----------
    x : ndarray, shape (N, 20)
    ref : ndarray, shape (12,)
        ``(x_T, x_0[0:6])``: what the target and leader observers estimate.

    Returns
    -------
    target_err, leader_err : ndarray, shape (M,)
        Target observer vs ``x_T``, leader observer vs ``x_0``, m (and m/s, m/s^2).
    """
    m = x.shape[0] - 1
    d = x[1:, PHI:INTEGRAL] - ref
    norms = np.sqrt((d * d).reshape(m, 6, 2).sum(axis=2)).reshape(m, 2, 3).max(axis=2)
    return norms[:, 0], norms[:, 1]


class _Coefficients:
    """Per-column coefficient arrays derived once from a Problem (B = 1)."""

    def __init__(self, problem: Problem):
        p = np.asarray(problem.params[0], dtype=np.float64)  # (N, 18)
        self.r = float(problem.r)
        self.leader_r_sign = float(problem.leader_r_sign)
        self.row_abs_sum_max = float(problem.row_abs_sum_max)
        self.a0 = np.asarray(problem.a0, dtype=np.float64)
        self.h = pinning_matrix(problem.indptr, problem.indices, self.a0)
        rep = lambda block: np.repeat(block, 2, axis=1)  # noqa: E731  levels -> (x, y) columns
        fol = p[1:]
        self.gain_sig2 = np.ascontiguousarray(
            np.hstack([rep(fol[:, ALPHA : ALPHA + 3]), rep(fol[:, GAMMA : GAMMA + 3])])
        )
        self.gain_sign = np.ascontiguousarray(
            np.hstack([rep(fol[:, BETA : BETA + 3]), rep(fol[:, KAPPA : KAPPA + 3])])
        )
        self.gain2 = 2.0 * self.gain_sig2
        self.k1 = p[:, K1 : K1 + 1].copy()
        self.k2 = p[:, K2 : K2 + 1].copy()
        self.k3 = p[:, K3 : K3 + 1].copy()
        self.sigma = p[:, SIGMA : SIGMA + 1].copy()
        self.sigma_over_r = self.sigma / self.r
        self.cos6 = np.repeat(p[1:, COS : COS + 1], 6, axis=1)
        self.sin6 = p[1:, SIN : SIN + 1] * np.tile([-1.0, 1.0], 3)  # R d = c d + s (-d_y, d_x)
        self.leader_offset6 = np.zeros(6)
        self.leader_offset6[0:2] = problem.leader_offset[0]
        self.drift_coef = drift_coefficients(self.r, self.leader_r_sign)


def evaluate(x: np.ndarray, target: np.ndarray, co: _Coefficients):
    """One evaluation of the right-hand side ``f(X, T)`` of the whole system.

    Parameters
    ----------
    x : ndarray, shape (N, 20)
    target : ndarray, shape (6,)
    co : _Coefficients

    Returns
    -------
    dx : ndarray, shape (N, 20)
        Time derivative of the state (leader observer columns 6..17 are zero).
    dtarget : ndarray, shape (6,)
    u, s : ndarray, shape (N, 2)
        Control input (21) and sliding surface (20).
    z : ndarray, shape (M, 12)
        Observer residuals (for the stiffness rho).
    ref : ndarray, shape (12,)
        ``(x_T, x_0[0:6])``, the true values the observers estimate.
    """
    dx = np.zeros_like(x)
    # Observers (9), (16): one CSR product for both observers, 12 columns.
    ref = np.concatenate((target, x[0, 0:6]))  # (10): phi_0 = x_T; and p_0, v_0, a_0
    obs = x[1:, PHI:INTEGRAL]
    z = observer_residuals(co.h, co.a0, obs, ref)
    dx[1:, PHI:INTEGRAL] = observer_derivatives(obs, z, co.gain_sig2, co.gain_sign, co.drift_coef)
    # Errors (18)-(19), surface (20), control (21).
    e = tracking_errors(x, target, co.leader_offset6, co.cos6, co.sin6)
    s, w = sliding_surface(e, x[:, INTEGRAL : INTEGRAL + 2], co.k1, co.k2, co.k3)
    u = control_law(e, w, s, co.r, co.sigma_over_r)
    # Integrate: (1), (3), (4) and dI = w; target (2).
    agent_derivatives(x, u, co.r, dx)
    dx[:, INTEGRAL : INTEGRAL + 2] = w
    return dx, target_derivative(target, co.r), u, s, z, ref


# --------------------------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------------------------
def _agent_name(row: int) -> str:
    return "leader" if row == 0 else f"follower {row}"


def _check_finite(
    x: np.ndarray, target: np.ndarray, k: int, dt: float, j: int, n: int, scheme: str = "explicit"
) -> None:
    """Raise SimulationError naming the first non-finite entry (time, agent, quantity)."""
    # Fast path: the sum of a finite array is finite unless it overflows; confirm on failure.
    if math.isfinite(float(x.sum()) + float(target.sum())):
        return
    bad_t = np.flatnonzero(~np.isfinite(target))
    bad_x = np.argwhere(~np.isfinite(x))
    if bad_t.size == 0 and bad_x.size == 0:
        return  # the sum overflowed, every entry is finite
    when = f"t = {k * dt:.9g} s (outer step {k}, sub-step {j} of {n})"
    if bad_x.size:
        row, col = (int(v) for v in bad_x[0])
        what = f"{_agent_name(row)}, {STATE_COLUMNS[col]} = {float(x[row, col]):.4g}"
        more = len(bad_x) + len(bad_t) - 1
    else:
        col = int(bad_t[0])
        what = f"target, {_TARGET_COLUMNS[col]} = {float(target[col]):.4g}"
        more = len(bad_t) - 1
    also = f" ({more} more non-finite entries)" if more > 0 else ""
    if scheme == "explicit":
        remedy = (
            "The explicit scheme became unstable: use a smaller dt, a smaller "
            "integration.substep_limit (<= 0.5), smaller initial observer errors or smaller "
            "observer gains."
        )
    else:
        remedy = (
            "The implicit scheme overflowed: check the initial state and the gains, or use a "
            "smaller dt."
        )
    raise SimulationError(f"non-finite state at {when}: {what}{also}. {remedy}")


def _substeps(rho: float, k: int, problem: Problem) -> int:
    """Number of sub-steps of outer step k: ``max(1, ceil(dt * rho / substep_limit))``."""
    dt, c, nmax = problem.dt, problem.substep_limit, problem.max_substeps
    q = dt * rho / c
    if math.isfinite(q) and q <= nmax:
        return max(1, math.ceil(q))
    need = (f"{math.ceil(q)}" if q < 1e15 else f"about {q:.3g}") if math.isfinite(q) else \
        "an unbounded number of"
    raise SimulationError(
        f"sub-step rule at t = {k * dt:.9g} s (outer step {k}): {need} sub-steps needed "
        f"(stiffness rho = {rho:.6g} 1/s, dt = {dt:g} s, substep_limit = {c:g}) but "
        f"max_substeps = {nmax}. Use a smaller dt, a larger integration.max_substeps, or "
        "smaller initial observer errors or observer gains."
    )


def finish_records(ri: int, record_steps: np.ndarray, n_steps: int, progress) -> None:
    """End of a run: every record step must have been met; report the last progress."""
    if ri != len(record_steps):
        raise ValueError(
            f"record_steps must be sorted and within 0..n_steps={n_steps}: {record_steps}"
        )
    if progress is not None:
        progress(n_steps)


def run_reference(
    problem: Problem,
    progress: Callable[[int], None] | None = None,
    solver: str = "coloured",
) -> dict:
    """Run the scheme ``problem.scheme`` on a single (B = 1) problem with NumPy/SciPy.

    ``"explicit"`` runs the scheme of this module; ``"implicit"`` runs
    :func:`ti_encircle.reference_implicit.run_implicit`.

    Parameters
    ----------
    problem : Problem
        ``batch`` must be 1; the leading batch axis of ``state0`` etc. is dropped in the output.
    progress : callable, optional
        ``progress(steps_done)`` every :data:`PROGRESS_EVERY` outer steps and at the end.
    solver : {"coloured", "jacobi"}
        Implicit scheme only: the observer solver, Gauss-Seidel by colour classes of a greedy
        colouring, or Jacobi (see :class:`ti_encircle.reference_implicit.ObserverSolver`).
        Ignored by the explicit scheme.

    Returns
    -------
    dict
        ``t`` (R,) s = ``record_steps * dt``; ``target`` (R, 6); ``agents`` (R, N, 6);
        ``u`` (R, N, 2) and ``s`` (R, N, 2) evaluated at the recorded states;
        ``target_obs_error`` (R, M), ``leader_obs_error`` (R, M);
        ``final_state`` (N, 20); ``final_target`` (6,);
        ``stats``: ``last_exceed_target``, ``last_exceed_leader`` (int, largest outer step k in
        0..n_steps whose max over followers of the observer error exceeds ``settle_tol``, -1 if
        none), ``peak_abs_u`` (float, max |u component| over every evaluation, sub-steps and the
        final state included), ``substeps_total`` (int, sum of n_k), ``substeps_max`` (int).
        The implicit scheme adds ``sweeps_total``, ``sweeps_max`` (int, observer sweeps per
        step), ``unconverged_steps`` (int, steps that stopped at ``implicit_max_sweeps`` without
        reaching ``implicit_tol``) and ``unconverged_max_change`` (float, the largest final sweep
        change of those, 0.0 if none); its ``substeps_total`` is n_steps, ``substeps_max`` 1.

    Raises
    ------
    SimulationError
        On a non-finite state, or when the sub-step rule needs more than ``max_substeps``.
    ValueError
        If ``problem.batch != 1``, or the scheme or solver is unknown.
    """
    scheme = getattr(problem, "scheme", "explicit")
    if scheme == "implicit":
        from .reference_implicit import run_implicit

        return run_implicit(problem, progress=progress, solver=solver)
    if scheme != "explicit":
        raise ValueError(f"unknown scheme {scheme!r}: use 'explicit' or 'implicit'")
    if problem.batch != 1 or problem.state0.shape[0] != 1:
        raise ValueError(f"the NumPy reference runs batch 1 only (got batch {problem.batch})")
    co = _Coefficients(problem)
    x = np.array(problem.state0[0], dtype=np.float64)  # (N, 20)
    target = np.array(problem.target0[0], dtype=np.float64)  # (6,)
    n_agents, m = x.shape[0], x.shape[0] - 1
    if x.shape[1] != STATE_WIDTH:
        raise ValueError(f"state0 has {x.shape[1]} columns, expected {STATE_WIDTH}")
    n_steps, dt, tol = int(problem.n_steps), float(problem.dt), float(problem.settle_tol)
    record_steps = np.asarray(problem.record_steps, dtype=np.int64)
    n_rec = len(record_steps)

    rec_target = np.empty((n_rec, 6))
    rec_agents = np.empty((n_rec, n_agents, 6))
    rec_u = np.empty((n_rec, n_agents, 2))
    rec_s = np.empty((n_rec, n_agents, 2))
    rec_terr = np.empty((n_rec, m))
    rec_lerr = np.empty((n_rec, m))

    last_t = last_l = -1
    peak_u = 0.0
    sub_total = sub_max = 0
    rec_list = [int(v) for v in record_steps]
    ri = 0
    next_rec = rec_list[0] if rec_list else -1

    _check_finite(x, target, 0, dt, 0, 0)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported by _check_finite
        for k in range(n_steps + 1):
            dx, dtg, u, s, z, ref = evaluate(x, target, co)
            peak_u = max(peak_u, float(np.max(np.abs(u))))
            terr, lerr = observer_errors(x, ref)
            if m and terr.max() > tol:
                last_t = k
            if m and lerr.max() > tol:
                last_l = k
            while k == next_rec:  # (a duplicated record step is recorded twice)
                rec_target[ri] = target
                rec_agents[ri] = x[:, 0:6]
                rec_u[ri] = u
                rec_s[ri] = s
                rec_terr[ri] = terr
                rec_lerr[ri] = lerr
                ri += 1
                next_rec = rec_list[ri] if ri < n_rec else -1
            if k == n_steps:
                break
            n = _substeps(observer_stiffness(z, co.gain2, co.row_abs_sum_max), k, problem)
            sub_total += n
            sub_max = max(sub_max, n)
            h = dt / n
            for j in range(1, n + 1):
                if j > 1:
                    dx, dtg, u, _, _, _ = evaluate(x, target, co)
                    peak_u = max(peak_u, float(np.max(np.abs(u))))
                x += h * dx
                target += h * dtg
                _check_finite(x, target, k, dt, j, n)
            if progress is not None and (k + 1) % PROGRESS_EVERY == 0 and k + 1 < n_steps:
                progress(k + 1)
    finish_records(ri, record_steps, n_steps, progress)

    return {
        "t": record_steps.astype(np.float64) * dt,
        "target": rec_target,
        "agents": rec_agents,
        "u": rec_u,
        "s": rec_s,
        "target_obs_error": rec_terr,
        "leader_obs_error": rec_lerr,
        "final_state": x,
        "final_target": target,
        "stats": {
            "last_exceed_target": int(last_t),
            "last_exceed_leader": int(last_l),
            "peak_abs_u": float(peak_u),
            "substeps_total": int(sub_total),
            "substeps_max": int(sub_max),
        },
    }
