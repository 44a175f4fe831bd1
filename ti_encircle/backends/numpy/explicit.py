"""The NumPy reference's explicit scheme, stage by stage (``integration.scheme = "explicit"``).

An independent implementation of the explicit scheme that the Taichi engine also implements: it
shares the engine's inputs (a :class:`~ti_encircle.problem.build.Problem`) but none of its step code, so
the two can check each other. The stages are those of :mod:`.stages`. Per outer step k of ``dt``:

1. evaluate ``f(X_k, T_k)``; the stiffness ``rho`` gives the number of sub-steps
   ``n_k = max(1, ceil(dt * rho / substep_limit))`` (error if ``n_k > max_substeps``);
2. take ``n_k`` explicit Euler sub-steps of ``h = dt / n_k``, every derivative taken from the state
   at the start of the sub-step, all states advanced together; ``rho`` is not re-checked;
3. after each sub-step any non-finite entry raises :class:`~ti_encircle.errors.SimulationError`.

Recording happens at the outer steps in ``problem.record_steps`` before step k is advanced; the
final state (k = n_steps) is evaluated but not advanced. The features act through their NumPy
stages (:mod:`.stage`): ``before_step`` at every outer step k (the slots, graph and packets of the
links, proximity's measure), ``before_substep`` before each later sub-step, the points of
:func:`evaluate`, ``observer_metrics`` and ``record`` where the errors are measured and recorded,
``target_step`` on the target's step and ``raw_fields`` at the end. Units: m, m/s, m/s^2, s.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ...errors import SimulationError
from ...problem.build import INTEGRAL, PHI, STATE_WIDTH, Problem
from ..contract import RawRun
from .loop import PROGRESS_EVERY, check_finite, finish_records, raw_run
from .stages import (
    Coefficients,
    agent_dynamics,
    control_law,
    observer_derivatives,
    observer_errors,
    observer_residuals,
    observer_stiffness,
    reference_state,
    sliding_surface,
    target_dynamics,
    tracking_errors,
)


def evaluate(x: np.ndarray, target: np.ndarray, co: Coefficients, t: float = 0.0):
    """One evaluation of the right-hand side ``f(X, T)`` of the whole system.

    The features act through their NumPy stages (``co.features``, :mod:`.stage`) at the points
    ``residuals`` (e.g. what imperfect links delivered), ``observer_step`` (another observer),
    ``leader_errors`` (e.g. against a rotating slot), ``own_noise`` (each agent's measurement
    of its own state: the errors and the law's reads), ``control_law`` (another law), ``control``
    (e.g. the avoidance push), ``feedforward``, ``filter_input`` (the safety filter),
    ``plant_input`` (e.g. a disturbance) and
    ``integral_rate`` (e.g. held while pushed), in that order.

    Parameters
    ----------
    x : ndarray, shape (N, 20)
    target : ndarray, shape (6,)
    co : Coefficients
    t : float
        Time of the evaluation, s (``k dt + (j - 1) h``): the stages that depend on it (the
        rotating slots, a disturbance) read it; nothing else does.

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
    fs = co.features
    dx = np.zeros_like(x)
    # Observers (9), (16): one CSR product for both observers, 12 columns.
    ref = reference_state(target, x[0])  # (10): phi_0 = x_T; and p_0, v_0, a_0
    obs = x[1:, PHI:INTEGRAL]
    residuals = fs.provider("residuals")
    z = observer_residuals(co.h, co.a0, obs, ref) if residuals is None else residuals(x, target)
    observer_step = fs.provider("observer_step")
    if observer_step is None:
        dx[1:, PHI:INTEGRAL] = observer_derivatives(obs, z, co.gain_sig2, co.gain_sign,
                                                    co.drift_coef)
    else:  # another observer in place of (9), (16)
        dx[1:, PHI:INTEGRAL] = observer_step(co, x, z)
    # Errors (18)-(19), surface (20), control (21).
    e = tracking_errors(x, target, co.leader_offset6, co.cos6, co.sin6)
    leader_errors = fs.provider("leader_errors")
    if leader_errors is not None:
        e[0] = leader_errors(x, target, t)
    x_law = x  # the state as the laws read it: each agent's own p, v, a measured
    own_noise = fs.provider("own_noise")
    if own_noise is not None:  # vehicle.state_noise: x_i + n_i; (18), (19) shift by n_i
        n_own = own_noise()
        e = e + n_own
        x_law = x.copy()
        x_law[:, 0:6] = x[:, 0:6] + n_own
    law = fs.provider("control_law")
    if law is None:
        s, w = sliding_surface(e, x[:, INTEGRAL : INTEGRAL + 2], co.k1, co.k2, co.k3)
        u = control_law(e, w, s, co.r, co.sigma_over_r)
    else:  # another law in place of (20)-(21)
        u, s, w = law(co, x_law, e)
    u = fs.fold("control", u)
    u = fs.fold("feedforward", co, x, t, u)
    u = fs.fold("filter_input", x, target, t, u)  # e.g. the safety filter (method: cbf)
    # Integrate: (1), (3), (4) (the plant receives u through the features' plant_input) and
    # dI = w; target (2).
    plant_r = fs.provider("plant_r")  # every agent's true r (vehicle.r), else the nominal
    agent_dynamics(x, co.plant_input(t, u), co.r if plant_r is None else plant_r(), dx)
    dx[:, INTEGRAL : INTEGRAL + 2] = fs.fold("integral_rate", w)
    return dx, target_dynamics(target, co.r), u, s, z, ref


def substeps(rho: float, k: int, problem: Problem) -> int:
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



def run_explicit(problem: Problem, progress: Callable[[int], None] | None = None) -> RawRun:
    """Run the explicit scheme on a single (B = 1) problem; see
    :func:`ti_encircle.backends.numpy.driver.run_reference` for the output and errors."""
    if problem.batch != 1 or problem.state0.shape[0] != 1:
        raise ValueError(f"the NumPy reference runs batch 1 only (got batch {problem.batch})")
    co = Coefficients(problem)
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

    fs = co.features
    check_finite(x, target, 0, dt, 0, 0)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported by check_finite
        for k in range(n_steps + 1):
            fs.each("before_step", k, x, target, co)  # e.g. the links, proximity's measure
            dx, dtg, u, s, z, ref = evaluate(x, target, co, k * dt)
            peak_u = max(peak_u, float(np.max(np.abs(u))))
            terr, lerr = observer_errors(x, ref)
            fs.each("observer_metrics", k, terr, lerr)  # e.g. a dropped follower leaves them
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
                fs.each("record", ri, x, ref)
                ri += 1
                next_rec = rec_list[ri] if ri < n_rec else -1
            if k == n_steps:
                break
            stiffness = fs.provider("observer_stiffness")  # another observer's (the linear law)
            rho = observer_stiffness(z, co.gain2, co.row_abs_sum_max) if stiffness is None \
                else stiffness(co, z)
            n = substeps(rho, k, problem)
            sub_total += n
            sub_max = max(sub_max, n)
            h = dt / n
            for j in range(1, n + 1):
                if j > 1:
                    fs.each("before_substep", x, target)  # e.g. the push of this state
                    dx, dtg, u, _, _, _ = evaluate(x, target, co, k * dt + (j - 1) * h)
                    peak_u = max(peak_u, float(np.max(np.abs(u))))
                x += h * dx
                # (2), or a feature's step of it (e.g. with input, exactly: docs/maneuver.md)
                target = fs.fold("target_step", target, k * dt + (j - 1) * h, h, target + h * dtg)
                check_finite(x, target, k, dt, j, n)
            if progress is not None and (k + 1) % PROGRESS_EVERY == 0 and k + 1 < n_steps:
                progress(k + 1)
    finish_records(ri, record_steps, n_steps, progress)

    rec = {"target": rec_target, "agents": rec_agents, "u": rec_u, "s": rec_s,
           "target_obs_error": rec_terr, "leader_obs_error": rec_lerr}
    return raw_run(record_steps.astype(np.float64) * dt, rec, x, target, {
        "last_exceed_target": int(last_t),
        "last_exceed_leader": int(last_l),
        "peak_abs_u": float(peak_u),
        "substeps_total": int(sub_total),
        "substeps_max": int(sub_max),
    }).replace(**fs.raw_fields())
