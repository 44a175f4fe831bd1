"""The stages of the NumPy reference, one function per paper equation, shared by both schemes.

Vectorised over agents: the neighbour sums of the observers (9) and (16) are one
``scipy.sparse`` CSR product per evaluation, ``Z = H @ O - a0[:, None] * ref``, with
``H = L + diag(a0)`` the follower Laplacian plus pinning and ``O`` the (M, 12) block of both
observers (6 columns each: levels p, v, a times coordinates x, y). Each function is named like
its Taichi counterpart (``func_x`` in :mod:`ti_encircle.backends.taichi.stages`), written
independently of it. Notation (docs/model.md): agent 0 is the leader, rows 1..M of the state the
followers, N = M + 1; a state row is ``(p, v, a, phi_p, phi_v, phi_a, p_hat, v_hat, a_hat, I)``,
every entry a 2-vector (x, y) (:mod:`ti_encircle.problem.build`). Units: m, m/s, m/s^2, s.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...problem.build import (ALPHA, BETA, COS, GAMMA, INTEGRAL, K1, K2, K3, KAPPA, PHI, PSI, SIGMA,
                              SIN, Problem)
from .stage import FeatureStages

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


def observer_drift(obs: np.ndarray, drift_coef: np.ndarray) -> np.ndarray:
    """The linear cascade terms of (9) and (16): ``(phi_v, phi_a, -r phi_a, v^, a^, -/+ r a^)``.

    Parameters
    ----------
    obs : ndarray, shape (M, 12)
    drift_coef : ndarray, shape (12,)
        From :func:`drift_coefficients`.

    Returns
    -------
    ndarray, shape (M, 12)
    """
    return obs[:, DRIFT_SOURCE] * drift_coef


def reference_state(target: np.ndarray, leader: np.ndarray) -> np.ndarray:
    """What the observers estimate, (10): ``(x_T, x_0[0:6])``, shape (12,) (the target's state
    for (9), the leader's (p, v, a) for (16)).

    Parameters
    ----------
    target : ndarray, shape (6,)
    leader : ndarray, shape (>= 6,)
        The leader's state row.
    """
    return np.concatenate((target, leader[0:6]))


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
    drift = observer_drift(obs, drift_coef)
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
    e[0] = leader_errors(x, target, leader_offset6)
    e[1:] = follower_errors(x, cos6, sin6)
    return e


def leader_errors(x: np.ndarray, target: np.ndarray, leader_offset6: np.ndarray) -> np.ndarray:
    """The leader's errors (18), ``(x_0 - x_T) - (l cos theta0, l sin theta0, 0, 0, 0, 0)``, (6,)."""
    return (x[0, 0:6] - target) - leader_offset6


def follower_errors(x: np.ndarray, cos6: np.ndarray, sin6: np.ndarray) -> np.ndarray:
    """The followers' errors (19), ``e_l = x_l - phi_l - R_i (psi_l - phi_l)``, shape (M, 6)
    (see :func:`tracking_errors` for ``cos6``, ``sin6``)."""
    phi = x[1:, PHI:PSI]
    d = x[1:, PSI:INTEGRAL] - phi  # psi_l - phi_l, levels p, v, a
    return (x[1:, 0:6] - phi) - (cos6 * d + sin6 * d[:, SWAP_XY])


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


def agent_dynamics(x: np.ndarray, u: np.ndarray, r: float, out: np.ndarray) -> None:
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


def target_dynamics(target: np.ndarray, r: float) -> np.ndarray:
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


class Coefficients:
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
        #: the NumPy stages of the active features (:mod:`.stage`), called at their points; they
        #: hold the run's state (the links, proximity's statistics): one Coefficients per run
        self.features = FeatureStages.of(problem)

    @property
    def stages(self) -> list:
        """The active features' NumPy stages, registry order (``features.stages``)."""
        return self.features.stages

    def set_slots(self, cos: np.ndarray, sin: np.ndarray) -> None:
        """New slots R_i of the followers (dropout with ``reassign``): ``cos``, ``sin`` (M,) of
        their angles into (19)'s ``cos6``, ``sin6``, and to every stage's ``slots_changed``."""
        self.cos6 = np.repeat(cos[:, None], 6, axis=1)
        self.sin6 = sin[:, None] * np.tile([-1.0, 1.0], 3)
        self.features.each("slots_changed", cos, sin)

    def plant_input(self, t: float, u: np.ndarray) -> np.ndarray:
        """What the plant (1) receives at time t from the control ``u`` (N, 2), m/s^2: ``u``
        through every stage's ``plant_input`` hook (e.g. plus a disturbance); ``u`` itself
        without one."""
        return self.features.fold("plant_input", t, u)
