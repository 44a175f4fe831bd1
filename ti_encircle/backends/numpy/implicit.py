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
   (:func:`~.inclusion.local_inclusion_solve`): Jacobi or Gauss-Seidel by colours (:class:`ObserverSolver`);
5. the followers' controllers (21) like step 3, with the tracking error (19) at k+1 built from
   the NEW observers of step 4.

The exact definition both backends implement is the project's spec of the implicit scheme; this
module is written independently of the Taichi kernels. It uses the stage functions of
:mod:`.stages` (shared with the explicit reference) for the errors and the surface, which are the
same in both schemes, and :mod:`.observer_solve` for step 4.

Units: m, m/s, m/s^2, s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ...problem.build import INTEGRAL, PHI, STATE_WIDTH, Problem
from ..contract import RawRun
from .loop import PROGRESS_EVERY, check_finite, finish_records, raw_run
from .observer_solve import SOLVERS, ObserverSolver
from .stages import (
    Coefficients,
    observer_drift,
    observer_errors,
    reference_state,
    sliding_surface,
    target_dynamics,
    tracking_errors,
)

__all__ = ["SOLVERS", "ObserverSolver", "project_sliding", "implicit_step", "run_implicit"]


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


def implicit_step(x: np.ndarray, target: np.ndarray, co: Coefficients, solver: ObserverSolver,
                  h: float, t: float = 0.0):
    """One outer step of the implicit scheme from ``(X, T)`` at t_k.

    The features act through their NumPy stages (``co.features``, :mod:`.stage`): ``target_step``
    on step 1, ``leader_errors``, ``control`` (an explicit input added to the nominal control, so
    that the projection of (21) sees it), ``feedforward`` and ``integral_rate`` on step 2,
    ``leader_implicit`` on step 3 and ``plant_input`` on what the plant (4) receives. A stage
    providing ``observer_step`` or ``control_law`` (the explicit scheme's) is refused.

    Parameters
    ----------
    x : ndarray, shape (N, 20)
        State at step k (not modified).
    target : ndarray, shape (6,)
    co : Coefficients
        Coefficients of the problem (:class:`.stages.Coefficients`).
    solver : ObserverSolver
        Built with the same step ``h``.
    h : float
        Step ``dt``, s.
    t : float
        Time of step k, ``k dt``, s (for the stages that depend on it).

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
    fs = co.features
    fs.refuse(("observer_step", "observer_stiffness", "control_law", "plant_r", "own_noise"),
              "implicit")  # solved below
    # 1. Target (2), explicit (or a feature's step of it, e.g. with input, exactly).
    target_new = fs.fold("target_step", target, t, h, target + h * target_dynamics(target, r))
    # 2. Errors (18), (19), surface (20) and the nominal input at step k.
    e = tracking_errors(x, target, co.leader_offset6, co.cos6, co.sin6)
    leader_errors = fs.provider("leader_errors")
    if leader_errors is not None:
        e[0] = leader_errors(x, target, t)
    integral = x[:, INTEGRAL : INTEGRAL + 2]
    s, w = sliding_surface(e, integral, co.k1, co.k2, co.k3)
    u_nom = e[:, 4:6] - w / r
    u_nom = fs.fold("control", u_nom)
    u_nom = fs.fold("feedforward", co, x, t, u_nom)  # from the observers at step k
    acc = x[:, 4:6]
    a_nom = acc + h * (-r * acc + r * u_nom)  # (4) without the sign term
    integral_new = integral + h * fs.fold("integral_rate", w)
    x_new = np.empty_like(x)
    x_new[:, 0:4] = x[:, 0:4] + h * x[:, 2:6]  # (1), (3): p+ = p + h v, v+ = v + h a
    x_new[:, INTEGRAL : INTEGRAL + 2] = integral_new
    x_new[0, PHI:INTEGRAL] = x[0, PHI:INTEGRAL]  # the leader has no observers
    s_tilde = np.empty_like(s)
    # 3. Leader: (18) at k+1 without the sign term, implicit sign of (21).
    leader_implicit = fs.provider("leader_implicit")
    if leader_implicit is None:
        s_tilde[0] = (a_nom[0] - target_new[4:6]) + integral_new[0]
    else:  # e.g. against the rotating slot's d''(t + h)
        s_tilde[0] = leader_implicit(a_nom[0], target_new, integral_new[0], t, h)
    zeta = np.empty_like(s)
    zeta[0] = project_sliding(s_tilde[0:1], h, co.sigma[0:1])[0]
    # 4. Observers (9), (16): explicit cascade w, implicit sig^2 and sign.
    obs = x[1:, PHI:INTEGRAL]
    obs_w = obs + h * observer_drift(obs, co.drift_coef)
    u = np.zeros_like(s)
    u[0] = u_nom[0] - co.sigma_over_r[0] * zeta[0]
    x_new[0, 4:6] = acc[0] + h * (-r * acc[0] + r * co.plant_input(t, u)[0])  # (4)
    ref_new = reference_state(target_new, x_new[0])  # (10): T+ and the NEW leader state
    obs_new, sweeps, change, converged = solver.solve(obs_w, ref_new)
    x_new[1:, PHI:INTEGRAL] = obs_new
    # 5. Followers: (19) at k+1 with the new observers, implicit sign of (21).
    phi_a, psi_a = obs_new[:, 4:6], obs_new[:, 10:12]
    dv = psi_a - phi_a
    rot = co.cos6[:, 4:6] * dv + co.sin6[:, 4:6] * dv[:, ::-1]  # R (a^+ - phi_a+)
    s_tilde[1:] = (a_nom[1:] - phi_a - rot) + integral_new[1:]
    zeta[1:] = project_sliding(s_tilde[1:], h, co.sigma[1:])
    u[1:] = u_nom[1:] - co.sigma_over_r[1:] * zeta[1:]
    x_new[1:, 4:6] = acc[1:] + h * (-r * acc[1:] + r * co.plant_input(t, u)[1:])  # (4)
    info = {
        "u": u, "s": s, "s_tilde": s_tilde, "zeta": zeta, "obs_w": obs_w, "ref_new": ref_new,
        "sweeps": sweeps, "change": change, "converged": converged,
    }
    return x_new, target_new, info


# --------------------------------------------------------------------------------------------
# Driver
# --------------------------------------------------------------------------------------------
def run_implicit(problem: Problem, progress: Callable[[int], None] | None = None,
                 solver: str = "coloured", exchange=None) -> RawRun:
    """Run the implicit scheme on a single (B = 1) problem; see ``run_reference`` (:mod:`.driver`).

    The output has the layout of the explicit run. The recorded ``u`` is the input of steps 3
    and 5 (with zeta) at the recorded state; at the final state (k = n_steps) it comes from a
    step that is computed but not applied, and whose observer solve is not counted in the sweep
    statistics (they cover the ``n_steps`` advanced steps).

    Parameters
    ----------
    problem : Problem
    progress : callable, optional
    solver : {"jacobi", "coloured"}
    exchange : class, optional
        The sampled scheme (:mod:`.sampled`): built as ``exchange(problem, co)``, it replaces
        the global observer solve by each follower's solve with held values and joins the
        run's stages; the run then has no solver statistics.

    Returns
    -------
    RawRun
        As ``run_reference`` (B = 1); its ``solver`` holds ``sweeps_total``, ``sweeps_max`` (int),
        ``unconverged_steps`` (int, steps that stopped at ``implicit_max_sweeps`` above
        ``implicit_tol``) and ``unconverged_max_change`` (float, largest final sweep change of
        those, 0.0 if none); ``substeps_total = n_steps`` and ``substeps_max = 1``.
    """
    if problem.batch != 1 or problem.state0.shape[0] != 1:
        raise ValueError(f"the NumPy reference runs batch 1 only (got batch {problem.batch})")
    co = Coefficients(problem)
    x = np.array(problem.state0[0], dtype=np.float64)
    target = np.array(problem.target0[0], dtype=np.float64)
    n_agents, m = x.shape[0], x.shape[0] - 1
    if x.shape[1] != STATE_WIDTH:
        raise ValueError(f"state0 has {x.shape[1]} columns, expected {STATE_WIDTH}")
    n_steps, dt, tol = int(problem.n_steps), float(problem.dt), float(problem.settle_tol)
    scheme = "implicit" if exchange is None else "sampled"
    if exchange is None:
        osolver = ObserverSolver(problem.indptr, problem.indices, co.a0, co.gain_sig2,
                                 co.gain_sign, dt, solver, problem.implicit_tol,
                                 problem.implicit_max_sweeps)
    else:
        osolver = exchange(problem, co)
        co.features = type(co.features)(co.features.stages + [osolver])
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

    fs = co.features
    check_finite(x, target, 0, dt, 0, 0, scheme=scheme)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported by check_finite
        for k in range(n_steps + 1):
            fs.each("before_step", k, x, target, co)  # e.g. proximity's measure
            x_new, target_new, info = implicit_step(x, target, co, osolver, dt, k * dt)
            u = info["u"]
            peak_u = max(peak_u, float(np.max(np.abs(u))))
            ref = reference_state(target, x[0])
            terr, lerr = observer_errors(x, ref)
            fs.each("observer_metrics", k, terr, lerr)
            if m and terr.max() > tol:
                last_t = k
            if m and lerr.max() > tol:
                last_l = k
            while k == next_rec:
                for key, val in (("target", target), ("agents", x[:, 0:6]), ("u", u),
                                 ("s", info["s"]), ("target_obs_error", terr),
                                 ("leader_obs_error", lerr)):
                    rec[key][ri] = val
                fs.each("record", ri, x, ref)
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
            check_finite(x, target, k, dt, 1, 1, scheme=scheme)
            if progress is not None and (k + 1) % PROGRESS_EVERY == 0 and k + 1 < n_steps:
                progress(k + 1)
    finish_records(ri, record_steps, n_steps, progress)
    return raw_run(record_steps.astype(np.float64) * dt, rec, x, target, {
        "last_exceed_target": int(last_t),
        "last_exceed_leader": int(last_l),
        "peak_abs_u": float(peak_u),
        "substeps_total": int(n_steps),
        "substeps_max": int(min(1, n_steps)),
    }, None if exchange is not None else {
        "sweeps_total": int(sweeps_total),
        "sweeps_max": int(sweeps_max),
        "unconverged_steps": int(unconverged),
        "unconverged_max_change": float(unconverged_change),
    }).replace(**fs.raw_fields())
