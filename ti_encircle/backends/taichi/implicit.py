"""Taichi kernel of the implicit scheme (``integration.scheme = "implicit"``).

Backward Euler on the set-valued sign and the sig^2 terms, the smooth cascade terms explicit
(docs/model.md, "The discrete schemes"): the sliding modes of (20)-(21) by a closed-form projection, the
observer levels of (9) and (16) by over-relaxed Gauss-Seidel sweeps of a closed-form per-follower
update and, where those are slow, damped semismooth Newton steps solved by conjugate gradients
(:mod:`.observer_solve`). Shares the stages of :mod:`.stages`, the array layouts and statistics of
:mod:`.layout` with the explicit kernels.
"""


import taichi as ti

from ...problem.build import BETA, COS, PHI, PSI, SIGMA, SIN, STATE_WIDTH
from .layout import CTRL, FAIL_NONFINITE, OVERFLOW, SCAL, STATS
from .cfg_setting import cfg_optimization
from .observer_solve import func_newton_cg, func_observer_sweep
from .member_tasks import func_member_range, func_member_tasks
from .stage import pack_of
from .stages import (
    func_agent_dynamics,
    func_control_law,
    func_follower_errors,
    func_leader_errors,
    func_observer_drift,
    func_observer_errors,
    func_record_index,
    func_reference_state,
    func_sliding_surface,
    func_target_dynamics,
)


def compile_settings():
    """Compile options of :func:`kernel_run_fused_implicit`, applied while it compiles.

    Taichi's control-flow-graph optimisation (``cfg_optimization``) took most of this kernel's
    compile time (measured side by side, fresh offline caches, the machine loaded by other jobs:
    44 s without it against 138 s with it) and changed its run time little (docs/model.md,
    "Compile time"). The explicit kernels compile without it too (their ``compile_settings``).
    The setting is restored afterwards (:func:`.cfg_setting.cfg_optimization`).
    """
    return cfg_optimization(False)


#: Sweeps between two checks that over-relaxation still shrinks the change.
OMEGA_CHECK = 25
#: Relaxation of the SSOR preconditioner of the Newton step's CG.
SSOR_OMEGA = 1.0


@ti.func
def func_clip_unit(x):
    return ti.min(1.0, ti.max(-1.0, x))


@ti.func
def func_implicit_smc(src: ti.template(), dst: ti.template(), params: ti.template(), scal: ti.template(),
                      b, i, e, ea_next_offset, h, with_ff: ti.template(), ff, t, fs: ti.template(),
                      fp: ti.template()):
    """Implicit sliding-mode step of agent ``i`` (closed form), writing p, v, a, I of ``dst``.

    With ``u_nom = e_a - w / r`` (21) without its switching term, the sliding variable (20) at
    k+1 would be ``s~ = a+_nom - ea_next_offset + I+``; backward Euler on the set-valued sign
    gives ``zeta = clip(s~ / (h sigma), -1, 1)`` (the projection of s~ onto [-h sigma, h sigma])
    and ``u = u_nom - (sigma / r) zeta``, so that ``s+ = s~ - h sigma zeta`` (0 when
    |s~| <= h sigma). ``ea_next_offset`` is what e_a+ subtracts from a+: the target's new
    acceleration (18) or the new observers' ``phi_a + R (a_hat - phi_a)`` (19). With
    ``with_ff`` (compile time) the feed-forward ``ff`` (rotation, R_i u^_0) is part of ``u_nom``
    (docs/maneuver.md). The features' ``control`` hooks (the push, from the positions at step k:
    docs/collisions.md) act on ``u_nom`` (so that the projection sees them) and on u; their
    ``integral_rate`` on the integral's rate; ``plant_input`` on what the plant receives.
    Returns (u, s, total).
    """
    r = scal[SCAL.r]
    sigma = params[b, i, SIGMA]
    u = ti.Vector.zero(ti.f64, 2)
    s = ti.Vector.zero(ti.f64, 2)
    total = 0.0
    for c in ti.static(range(2)):
        w, integral, s[c] = func_sliding_surface(src, params, b, i, e, c)  # (20) at step k
        u_nom = func_control_law(e[4 + c], w, r, sigma, 0.0)  # (21) without its switching term
        for S in ti.static(fs.control):
            u_nom = S.control(pack_of(fp, S), b, i, c, u_nom)
        if ti.static(with_ff):
            u_nom = u_nom + ff[c]
        a = src[b, i, 4 + c]
        rate = w
        for S in ti.static(fs.integral_rate):
            rate = S.integral_rate(pack_of(fp, S), b, i, rate)
        new_i = integral + h * rate
        s_pred = a + h * (-r * a + r * u_nom) - ea_next_offset[c] + new_i
        zeta = func_clip_unit(s_pred / (h * sigma))
        u[c] = func_control_law(e[4 + c], w, r, sigma, zeta)  # (21), sign(s) -> zeta
        for S in ti.static(fs.control):
            u[c] = S.control(pack_of(fp, S), b, i, c, u[c])
        if ti.static(with_ff):
            u[c] = u[c] + ff[c]
        u_plant = u[c]
        for S in ti.static(fs.plant_input):
            u_plant = S.plant_input(pack_of(fp, S), b, i, c, t, u_plant)
        total += func_agent_dynamics(src, dst, b, i, c, u_plant, new_i, r, h)
    return u, s, total


@ti.func
def func_pass_implicit(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                       tdst: ti.template(), params: ti.template(), leader_offset: ti.template(),
                       indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                       scal: ti.template(), ctrl: ti.template(), stats: ti.template(),
                       work: ti.template(), rec_target: ti.template(), rec_agents: ti.template(), rec_u: ti.template(),
                       rec_s: ti.template(), rec_terr: ti.template(), rec_lerr: ti.template(),
                       b, h, j, final, warm_start, t, fs: ti.template(), fp: ti.template()):
    """One implicit step of member b: target (2) -> leader SMC -> observers (9), (16) by sweeps
    (and, with ``ctrl[CTRL.newton_after] > 0``, Newton-CG steps after that many sweeps) ->
    followers' SMC. Returns (et2, el2, umax, bad) as func_pass_range. With ``final`` = 1 the
    step is computed (for the control u recorded at the last state) but counts in no statistic
    (the engine does not take it)."""
    n = src.shape[1]
    et2 = 0.0
    el2 = 0.0
    umax = 0.0
    total = 0.0
    # records of step k (before anything moves)
    if j >= 0:
        for c in ti.static(range(6)):
            rec_target[b, j, c] = tsrc[b, c]
        for i in range(n):
            for c in ti.static(range(6)):
                rec_agents[b, j, i, c] = src[b, i, c]
    # 1. target (2), explicit
    total += func_target_dynamics(tsrc, tdst, scal[SCAL.r], b, h)
    for S in ti.static(fs.target_step):  # e.g. (2) with input, exactly
        S.target_step(pack_of(fp, S), tsrc, tdst, scal[SCAL.r], b, h, t)
    # 2. leader: errors (18) at k, implicit SMC against the target's new acceleration (and,
    # rotating, the slot's d''(t + h): s~_0 = a_nom - a_T+ - d''(t + h) + I+)
    e = ti.Vector.zero(ti.f64, 6)
    off0 = ti.Vector([tdst[b, 4], tdst[b, 5]])
    ff = ti.Vector.zero(ti.f64, 2)
    if ti.static(fs.has_leader_implicit):  # e.g. the rotating slot
        e, off0, ff = fs.leader_implicit.leader_implicit(
            pack_of(fp, fs.leader_implicit), src, tsrc, tdst, params, leader_offset, scal[SCAL.r],
            b, t, h)
    else:
        e = func_leader_errors(src, tsrc, leader_offset, b)
    u, s, tot = func_implicit_smc(src, dst, params, scal, b, 0, e, off0, h,
                                  ti.static(fs.has_leader_implicit), ff, t, fs, fp)
    total += tot
    umax = ti.max(umax, ti.max(ti.abs(u[0]), ti.abs(u[1])))
    if j >= 0:
        for c in ti.static(range(2)):
            rec_u[b, j, 0, c] = u[c]
            rec_s[b, j, 0, c] = s[c]
    # 3. observers: warm start, then Gauss-Seidel sweeps. The start is the explicit predictor w
    # plus what the implicit terms did in the previous step (dst still holds the state of step
    # k - 1): exact in steady tracking, and close while the leader's unknown input drives (16).
    for i in range(1, n):
        for c in range(12):  # run-time column loops here and below: one copy of the code
            warm = src[b, i, PHI + c] + h * func_observer_drift(src, scal[SCAL.r], scal[SCAL.r_sign], b, i, c)
            if warm_start == 1:
                warm += (src[b, i, PHI + c] - dst[b, i, PHI + c]) - h * func_observer_drift(dst, scal[SCAL.r], scal[SCAL.r_sign], b, i, c)
            dst[b, i, PHI + c] = warm
    # A column whose consensus o = ref+ (for which z+ = 0 for every follower) satisfies every
    # follower's inclusion, |ref+ - w_i| <= h g2_i, has that as its unique solution: no sweeps.
    active = ti.Vector([1 for _ in ti.static(range(12))])
    for i in range(1, n):
        for c in range(12):
            ref = func_reference_state(tdst, dst, b, c)
            w = src[b, i, PHI + c] + h * func_observer_drift(src, scal[SCAL.r], scal[SCAL.r_sign], b, i, c)
            g2 = params[b, i, 6 * (c // 6) + BETA + (c % 6) // 2]
            if ti.abs(ref - w) > h * g2:
                active[c] = 2  # consensus fails somewhere: sweep this column
    n_active = 0
    for c in range(12):
        if active[c] == 1:
            active[c] = 0
            ref = func_reference_state(tdst, dst, b, c)
            for i in range(1, n):
                dst[b, i, PHI + c] = ref
        else:
            active[c] = 1
            n_active += 1
    sweeps = 0
    newton = 0
    cg = 0
    change = 0.0
    tol = scal[SCAL.implicit_tol]
    max_sweeps = ti.cast(ctrl[CTRL.max_sweeps], ti.i32)
    newton_after = ti.cast(ctrl[CTRL.newton_after], ti.i32)
    newton_max = ti.cast(ctrl[CTRL.newton_max], ti.i32)
    cg_max = ti.cast(ctrl[CTRL.cg_max], ti.i32)
    omega = stats[b, STATS.omega]
    if n > 1 and n_active > 0:
        checked = 1.0e300  # the change at the last omega check
        since = 0
        while sweeps < max_sweeps:
            # once Newton has started, the sweeps between its steps are plain Gauss-Seidel:
            # over-relaxed ones undid its progress (measured: a path of 1,000 pinned once ran 8
            # steps into the cap at omega = 1.475, none at omega = 1, in a quarter of the time)
            change = func_observer_sweep(src, dst, tdst, params, indptr, indices, a0,
                                         scal[SCAL.r], scal[SCAL.r_sign], b, h,
                                         ti.select(newton > 0, 1.0, omega), active)
            sweeps += 1
            if change <= tol:
                break
            if (newton_after > 0 and sweeps >= newton_after and newton < newton_max
                    and sweeps < max_sweeps):  # a Newton step is always checked by a sweep
                it = func_newton_cg(src, dst, tdst, params, indptr, indices, a0, work,
                                    scal[SCAL.r], scal[SCAL.r_sign], b, h, 0.1 * tol, cg_max,
                                    SSOR_OMEGA, active)
                if it >= 0:  # -1: no column needed a Newton step
                    cg += it
                    newton += 1
            elif newton == 0:
                # over-relaxation can cycle on the non-smooth update: if 25 sweeps did not
                # shrink the change, halve omega - 1 (for the rest of the run). Not once Newton
                # has started: its sweeps run at omega = 1.
                since += 1
                if since == OMEGA_CHECK:
                    if omega > 1.0 and change >= checked:
                        omega = 1.0 + 0.5 * (omega - 1.0)
                        if omega < 1.01:
                            omega = 1.0
                        stats[b, STATS.omega_cuts] += 1.0
                    checked = change
                    since = 0
    stats[b, STATS.omega] = omega
    if n > 1 and final == 0:
        stats[b, STATS.sweeps_total] += ti.cast(sweeps, ti.f64)
        stats[b, STATS.sweeps_max] = ti.max(stats[b, STATS.sweeps_max], ti.cast(sweeps, ti.f64))
        stats[b, STATS.newton_total] += ti.cast(newton, ti.f64)
        stats[b, STATS.cg_total] += ti.cast(cg, ti.f64)
        stats[b, STATS.cg_max] = ti.max(stats[b, STATS.cg_max], ti.cast(cg, ti.f64))
        if not change <= tol:
            stats[b, STATS.unconverged] += 1.0
            stats[b, STATS.unconverged_max] = ti.max(stats[b, STATS.unconverged_max], change)
    # 4. followers: errors (19) at k, implicit SMC against the new observers
    for i in range(1, n):
        e_i = func_follower_errors(src, params, b, i)
        co = params[b, i, COS]
        si = params[b, i, SIN]
        off = ti.Vector.zero(ti.f64, 2)  # phi_a+ + R (a_hat+ - phi_a+)
        dx = dst[b, i, PSI + 4] - dst[b, i, PHI + 4]
        dy = dst[b, i, PSI + 5] - dst[b, i, PHI + 5]
        off[0] = dst[b, i, PHI + 4] + (co * dx - si * dy)
        off[1] = dst[b, i, PHI + 5] + (si * dx + co * dy)
        ff_i = ti.Vector.zero(ti.f64, 2)  # rotation, R_i u^_0 (from the observers at step k)
        for S in ti.static(fs.feedforward):
            ff_i = ff_i + S.feedforward(pack_of(fp, S), src, params, leader_offset, scal[SCAL.r], b,
                                        i, t)
        u_i, s_i, tot_i = func_implicit_smc(src, dst, params, scal, b, i, e_i, off, h,
                                            ti.static(fs.has_feedforward), ff_i, t, fs, fp)
        for c in range(12):
            total += dst[b, i, PHI + c]
        total += tot_i
        umax = ti.max(umax, ti.max(ti.abs(u_i[0]), ti.abs(u_i[1])))
        et_i, el_i = func_observer_errors(src, tsrc, b, i)
        et2 = ti.max(et2, et_i)
        el2 = ti.max(el2, el_i)
        if j >= 0:
            for c in ti.static(range(2)):
                rec_u[b, j, i, c] = u_i[c]
                rec_s[b, j, i, c] = s_i[c]
            rec_terr[b, j, i - 1] = ti.sqrt(et_i)
            rec_lerr[b, j, i - 1] = ti.sqrt(el_i)
            for S in ti.static(fs.record):  # e.g. output.observer_components
                S.record(pack_of(fp, S), src, tsrc, b, j, i)
    bad = ti.select(ti.abs(total) <= OVERFLOW, 0, 1)
    return et2, el2, umax, bad


@ti.func
def func_take_step(state_a: ti.template(), state_b: ti.template(), target_a: ti.template(),
                   target_b: ti.template(), stats: ti.template(), b, k, final, tol2, et2, el2,
                   umax, bad, keep: ti.template()):
    """The end of an implicit (or sampled) step k of member b: its statistics (peak |u|, the
    last steps above the settling tolerance, a non-finite failure) and, unless it failed or is
    the final evaluation, the step taken: the buffers' contents swapped, so that ``state_b``
    keeps step k for the next warm start (cheap beside the sweeps; one call site of the pass
    instead of two halves the compile time). With ``keep`` False (compile time: the sampled
    scheme, which starts nothing from ``state_b``) step k+1 is copied into ``state_a`` instead,
    half the memory traffic; ``state_b`` then holds k+1 too, and a step writes every entry it
    reads back, so the runs are the same."""
    stats[b, STATS.peak_u] = ti.max(stats[b, STATS.peak_u], umax)
    if et2 > tol2:
        stats[b, STATS.last_t] = ti.cast(k, ti.f64)
    if el2 > tol2:
        stats[b, STATS.last_l] = ti.cast(k, ti.f64)
    if final == 1:
        pass
    elif bad != 0:
        stats[b, STATS.fail] = FAIL_NONFINITE
        stats[b, STATS.fail_step] = ti.cast(k, ti.f64)
    else:
        stats[b, STATS.sub_total] += 1.0
        stats[b, STATS.sub_max] = 1.0
        for i in range(state_a.shape[1]):
            for c in ti.static(range(STATE_WIDTH)):
                tmp = state_a[b, i, c]
                state_a[b, i, c] = state_b[b, i, c]
                if ti.static(keep):
                    state_b[b, i, c] = tmp
        for c in ti.static(range(6)):
            tmp = target_a[b, c]
            target_a[b, c] = target_b[b, c]
            if ti.static(keep):
                target_b[b, c] = tmp


@ti.func
def func_implicit_steps(state_a: ti.template(), state_b: ti.template(), target_a: ti.template(),
                        target_b: ti.template(), params: ti.template(),
                        leader_offset: ti.template(), indptr: ti.template(),
                        indices: ti.template(), a0: ti.template(), scal: ti.template(),
                        ctrl: ti.template(), stats: ti.template(), rec_target: ti.template(),
                        rec_agents: ti.template(), rec_u: ti.template(), rec_s: ti.template(),
                        rec_terr: ti.template(), rec_lerr: ti.template(), work: ti.template(),
                        fs: ti.template(), fp: ti.template()):
    """The implicit scheme over outer steps ``ctrl[CTRL.k_start] <= k < ctrl[CTRL.k_end]``.

    Parallel over members b, serial in time; the state is in ``state_a``, each step is computed
    into ``state_b`` (which holds the previous step, for the warm start) and the two swapped. One implicit step per outer step (no sub-steps). Step ``k = n_steps`` is computed into the spare
    buffer for the u it records, and not taken. The body of the implicit kernel (:mod:`.pipeline`,
    one instance per set of active features): its loop over members is the outermost, parallel
    loop; the hook ``implicit_step_start`` (e.g. proximity and the push of the state at t_k) runs
    before each step.
    """
    dt = scal[SCAL.dt]
    tol2 = scal[SCAL.tol] * scal[SCAL.tol]
    n_steps = ctrl[CTRL.n_steps]
    rec_interval = ctrl[CTRL.rec_interval]
    n_mem = state_a.shape[0]
    k0 = ti.cast(ctrl[CTRL.k_start], ti.i32)
    k1 = ti.cast(ctrl[CTRL.k_end], ti.i32)
    ti.loop_config(block_dim=1)  # one task of contiguous members an item (.member_tasks)
    for task in range(func_member_tasks(n_mem)):
        lo, hi = func_member_range(n_mem, task)
        for b in range(lo, hi):
            for k in range(k0, k1):
                if stats[b, STATS.fail] == 0.0:
                    j = func_record_index(k, n_steps, rec_interval)
                    final = ti.select(k == n_steps, 1, 0)
                    h = dt  # also for k = n_steps: that step is computed for its u, not taken
                    for S in ti.static(fs.implicit_step_start):
                        S.implicit_step_start(pack_of(fp, S), state_a, target_a, stats, b, k)
                    et2, el2, umax, bad = func_pass_implicit(
                        state_a, state_b, target_a, target_b, params, leader_offset, indptr,
                        indices, a0, scal, ctrl, stats, work, rec_target, rec_agents, rec_u, rec_s,
                        rec_terr, rec_lerr, b, h, j, final, ti.select(k > 0, 1, 0),
                        ti.cast(k, ti.f64) * dt, fs, fp)
                    func_take_step(state_a, state_b, target_a, target_b, stats, b, k, final, tol2,
                                   et2, el2, umax, bad, True)

