"""Taichi kernels of the explicit scheme (``integration.scheme = "explicit"``).

Kernels (``kernel_*``) are entry points; ``func_*`` are device helpers; the stages of a step, one
per paper equation, are in :mod:`.stages` (shared with the implicit kernel). The discrete scheme
is the one written out in docs/model.md ("The discrete schemes") and mirrored, independently, by
:mod:`ti_encircle.backends.numpy.explicit`. Two launch strategies, chosen by
:mod:`ti_encircle.backends.taichi.engine`:

* :func:`kernel_run_fused` advances many steps per launch. Its outermost loop runs in parallel
  over ensemble members; each member's time loop is serial inside the kernel (no launch cost per
  step: for small and medium swarms and for ensembles).
* :func:`kernel_step` advances one (sub-)step per launch, parallel over agents, reading ``src``
  and writing ``dst`` (double-buffered: the engine swaps the two, nothing is copied). For huge
  swarms.

Each piece of a step appears at one call site of each kernel (Taichi inlines every ``ti.func``
where it is called, and compile time grows faster than the code), and each kernel has a plain
and a full instance (the template argument ``full``).

Importing this module defines the kernels but compiles nothing and does not call ``ti.init``.
"""

import taichi as ti

from ...problem.build import BETA, PHI, SIGMA
from .layout import (
    C_BLOCK,
    C_FIRST,
    C_K_END,
    C_K_START,
    C_MAX_SUB,
    C_N_STEPS,
    C_REC_INTERVAL,
    C_SUB_N,
    FAIL_NONFINITE,
    FAIL_SUBSTEPS,
    OVERFLOW,
    S_DT,
    S_LIMIT,
    S_AVOID,
    S_LEADER_FF,
    S_PROX,
    S_R,
    S_R_SIGN,
    S_ROWSUM,
    S_TOL,
    ST_BAD,
    ST_FAIL,
    ST_FAIL_RHO,
    ST_FAIL_STEP,
    ST_FAIL_SUB,
    ST_LAST_L,
    ST_LAST_T,
    ST_MAX_EL2,
    ST_MAX_ET2,
    ST_N_GUESS,
    ST_PARITY,
    ST_PEAK_U,
    ST_RHO,
    ST_SUB_MAX,
    ST_SUB_TOTAL,
    f64_1,
    f64_2,
    f64_3,
    f64_4,
    i32_1,
    i64_1,
    state_2,
    state_3,
    state_4,
)
from .double_buffer import Half
from ...features.proximity.taichi import (func_copy_positions, func_integral_rate,
                                          func_member_proximity)
from ...features.proximity.grid import i32_2
from ...features.target_input.taichi import (M_KIND, M_OMEGA, M_T, func_feedforward,
                                             func_leader_errors_rotating, func_target_exact)
from ...features.communication.taichi import (CC_ON, CN_ROWSUM, func_comm_drop_errors,
                                              func_comm_residuals, func_comm_step, i32_2)
from ...features.observer_components.taichi import func_record_components
from .stages import (
    func_agent_dynamics,
    func_control_law,
    func_follower_errors,
    func_leader_errors,
    func_leader_feedforward,
    func_observer_drift,
    func_observer_errors,
    func_observer_residuals,
    func_observer_stiffness,
    func_record_index,
    func_sign,
    func_sliding_surface,
    func_target_dynamics,
)


@ti.func
def func_advance_agent(src: ti.template(), dst: ti.template(), target: ti.template(),
                       params: ti.template(), leader_offset: ti.template(), scal: ti.template(),
                       b, i, z, h, acc: ti.template(), man: ti.template(), t,
                       full: ti.template()):
    """One explicit Euler (sub-)step of agent ``i``, reading ``src`` and writing ``dst``.

    Stages in the paper's order: observers (9), (16) (followers only), errors (18) (leader) or
    (19) (followers), sliding surface (20), control (21), dynamics (1), (3), (4). Every derivative
    is taken from ``src``. Returns (u, s, total) with u, s the 2-vectors of (21), (20) at ``src``
    and total the sum of every value written (non-finite if any of them is). With
    ``scal[S_AVOID]`` set, the push ``acc[b, i]`` (m/s^2, :mod:`.collisions`) is added to (21).
    With ``man[M_OMEGA] != 0`` the leader's errors are against its rotating slot and (21) adds the
    rotation's feed-forward at the step's time t (:mod:`.maneuver`). With ``full`` False (a
    compile-time flag: the plain kernels) neither the push nor the rotation is compiled in.
    """
    r = scal[S_R]
    total = 0.0
    e = ti.Vector.zero(ti.f64, 6)  # e_p, e_v, e_a, each (x, y)
    rotating = man[M_OMEGA] != 0.0
    if i == 0:
        if ti.static(not full):
            e = func_leader_errors(src, target, leader_offset, b)
        elif rotating:
            e = func_leader_errors_rotating(src, target, leader_offset, man, b, t)
        else:
            e = func_leader_errors(src, target, leader_offset, b)
    else:
        e = func_follower_errors(src, params, b, i)
        # Observers (9) (obs = 0) and (16) (obs = 1): drift - g1 sig^2(z) - g2 sign(z).
        for obs in ti.static(range(2)):
            for lvl in ti.static(range(3)):
                g_sig = params[b, i, 6 * obs + lvl]
                g_sgn = params[b, i, 6 * obs + BETA + lvl]
                for c in ti.static(range(2)):
                    col = 6 * obs + 2 * lvl + c
                    zc = z[col]
                    drift = func_observer_drift(src, r, scal[S_R_SIGN], b, i, col)
                    # sig^2(z) = |z|^2 sign(z) = z |z|
                    new = src[b, i, PHI + col] + h * (drift - g_sig * zc * ti.abs(zc) - g_sgn * func_sign(zc))
                    dst[b, i, PHI + col] = new
                    total += new
    sigma = params[b, i, SIGMA]
    u = ti.Vector.zero(ti.f64, 2)
    s = ti.Vector.zero(ti.f64, 2)
    ff = ti.Vector.zero(ti.f64, 2)
    lff = False  # issue 28: controller.leader_feedforward, the followers' R_i u^_0 in (21)
    if ti.static(full):
        if rotating:
            ff = func_feedforward(src, params, leader_offset, man, r, b, i, t)
        lff = i > 0 and scal[S_LEADER_FF] > 0.0
        if lff:
            ff = ff + func_leader_feedforward(src, params, leader_offset, r, b, i)
    for c in ti.static(range(2)):
        w, integral, s[c] = func_sliding_surface(src, params, b, i, e, c)
        u[c] = func_control_law(e[4 + c], w, r, sigma, func_sign(s[c]))  # (21)
        rate = w  # the integral's rate: w, held at 0 while pushed (safety.hold_integral)
        if ti.static(full):
            if scal[S_AVOID] > 0.0:  # + the push (docs/collisions.md); off: bit-identical
                u[c] += acc[b, i, c]
            if rotating or lff:
                u[c] = u[c] + ff[c]  # (21) with the rotation's feed-forward f (and R_i u^_0)
            rate = func_integral_rate(acc, scal, b, i, w)
        total += func_agent_dynamics(src, dst, b, i, c, u[c], integral + h * rate, r, h)
    return u, s, total


@ti.func
def func_agent(src: ti.template(), dst: ti.template(), tsrc: ti.template(), tdst: ti.template(),
               params: ti.template(), leader_offset: ti.template(), indptr: ti.template(),
               indices: ti.template(), a0: ti.template(), scal: ti.template(),
               rec_target: ti.template(), rec_agents: ti.template(), rec_u: ti.template(),
               rec_s: ti.template(), rec_terr: ti.template(), rec_lerr: ti.template(),
               b, i, h, first, j, acc: ti.template(), man: ti.template(), t, held: ti.template(),
               noise: ti.template(), deliv: ti.template(), comm_on, rec_comp: ti.template(),
               full: ti.template()):
    """Everything one (sub-)step does for agent ``i`` (the leader also advances the target).

    Neighbour sums (9), (16) -> stiffness -> (first sub-step of a step) observer errors and the
    record at index ``j`` (if ``j >= 0``) -> :func:`func_advance_agent`. Returns
    (rho_i, et2_i, el2_i, |u_i|_inf, bad_i) with bad_i = 1 if a written value is non-finite or
    beyond :data:`OVERFLOW`. With ``full`` False the features (communication, the target's
    input, the push, the rotation) are not compiled in.
    """
    rho = 0.0
    et2 = 0.0
    el2 = 0.0
    z = ti.Vector.zero(ti.f64, 12)
    if i > 0:
        if ti.static(not full):
            z = func_observer_residuals(src, tsrc, indptr, indices, a0, b, i)
        elif comm_on == 1:  # issue 13: what follower i received (backends/taichi/comm.py)
            z = func_comm_residuals(src, tsrc, indptr, indices, a0, held, noise, deliv, b, i)
        else:
            z = func_observer_residuals(src, tsrc, indptr, indices, a0, b, i)
        rho = func_observer_stiffness(params, b, i, z)
        if first == 1:
            et2, el2 = func_observer_errors(src, tsrc, b, i)
            if ti.static(full):
                if comm_on == 1:  # issue 13: a dropped follower is left out of the metrics
                    et2, el2 = func_comm_drop_errors(deliv, indptr, b, i, et2, el2)
            if j >= 0:
                rec_terr[b, j, i - 1] = ti.sqrt(et2)
                rec_lerr[b, j, i - 1] = ti.sqrt(el2)
                func_record_components(src, tsrc, rec_comp, b, j, i)  # output.observer_components
    if first == 1 and j >= 0:
        for c in ti.static(range(6)):
            rec_agents[b, j, i, c] = src[b, i, c]
    u, s, total = func_advance_agent(src, dst, tsrc, params, leader_offset, scal, b, i, z, h, acc,
                                     man, t, full)
    if first == 1 and j >= 0:
        for c in ti.static(range(2)):
            rec_u[b, j, i, c] = u[c]
            rec_s[b, j, i, c] = s[c]
    if i == 0:
        if first == 1 and j >= 0:
            for c in ti.static(range(6)):
                rec_target[b, j, c] = tsrc[b, c]
        total += func_target_dynamics(tsrc, tdst, scal[S_R], b, h)
        if ti.static(full):
            if man[M_KIND] != 0.0:
                func_target_exact(tsrc, tdst, man, scal[S_R], b, h, t)  # (2) with input, exactly
    bad = ti.select(ti.abs(total) <= OVERFLOW, 0, 1)  # NaN fails the comparison too
    return rho, et2, el2, ti.max(ti.abs(u[0]), ti.abs(u[1])), bad


@ti.func
def func_pass_range(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                     tdst: ti.template(), params: ti.template(), leader_offset: ti.template(),
                     indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                     scal: ti.template(), rec_target: ti.template(), rec_agents: ti.template(),
                     rec_u: ti.template(), rec_s: ti.template(), rec_terr: ti.template(),
                     rec_lerr: ti.template(), b, h, first, j, i0, i1, acc: ti.template(),
                     man: ti.template(), t, held: ti.template(), noise: ti.template(),
                     deliv: ti.template(), comm_on, rec_comp: ti.template(), full: ti.template()):
    """One (sub-)step of agents ``i0 <= i < i1`` of member b in turn; returns the maxima over them."""
    rho = 0.0
    et2 = 0.0
    el2 = 0.0
    umax = 0.0
    bad = 0
    for i in range(i0, i1):
        r_i, et_i, el_i, u_i, bad_i = func_agent(
            src, dst, tsrc, tdst, params, leader_offset, indptr, indices, a0, scal,
            rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr, b, i, h, first, j, acc, man, t,
            held, noise, deliv, comm_on, rec_comp, full)
        rho = ti.max(rho, r_i)
        et2 = ti.max(et2, et_i)
        el2 = ti.max(el2, el_i)
        umax = ti.max(umax, u_i)
        bad = bad | bad_i
    return rho, et2, el2, umax, bad


@ti.kernel
def kernel_run_fused(
    state: state_4, target: state_3,
    params: f64_3, leader_offset: f64_2, indptr: i32_1, indices: i32_1, a0: f64_1,
    scal: f64_1, ctrl: i64_1, stats: f64_2,
    rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4, rec_terr: f64_3, rec_lerr: f64_3,
    px_prm: f64_1, px_bucket: i32_2, px_counts: i32_2, px_start: i32_2, px_order: i32_2,
    px_lists: i32_2, px_acc: f64_3, px_out: f64_2, px_pos: f64_3, px_tgt: f64_2,
    man: f64_1,
    cctrl: i64_1, cscal: f64_1, members: i64_1, held: f64_3, noise: f64_3, deliv: i32_2, ge: i32_2,
    ccount: f64_2, ring: f64_4,
    rec_comp: f64_4,
    full: ti.template(),
):
    """Advance every member over outer steps ``ctrl[C_K_START] <= k < ctrl[C_K_END]``.

    The outer loop is parallel over members b; each member's time loop is serial. ``state``
    (2, B, N, 20) and ``target`` (2, B, 6) are double buffers: the state alternates between
    their halves 0 and 1 (``stats[b, ST_PARITY]`` says which holds it; nothing is copied), and
    the pass, the communication update and the position copy each have one call site, reading
    the half ``par`` chosen at run time (:class:`~.double_buffer.Half`). Each outer step first runs a pass with the previous step's sub-step
    count n; the pass also yields the stiffness rho of the state it started from, and if the rule
    ``n_k = max(1, ceil(dt rho rowsum / limit))`` asks for another count the pass is redone from
    the untouched buffer. n_k - 1 further sub-steps follow. Step ``k = n_steps`` is evaluated with
    h = 0 (recorded, not advanced).

    ``full`` (compile time; Taichi compiles one instance per value) compiles in the features of
    issues 11-13 (proximity and the push, the target's input and the rotating ring,
    communication), each behind its run-time switch; the plain instance
    (``full`` False) has none of them, a fraction of the code, and is what runs without them
    (``RunBuffers.features_on``): its arithmetic is the full instance's with the switches off.
    """
    dt = scal[S_DT]
    tol2 = scal[S_TOL] * scal[S_TOL]
    rho_scale = dt * scal[S_ROWSUM] / scal[S_LIMIT]
    n_steps = ctrl[C_N_STEPS]
    rec_interval = ctrl[C_REC_INTERVAL]
    max_sub = ti.cast(ctrl[C_MAX_SUB], ti.f64)
    comm_on = ti.cast(cctrl[CC_ON], ti.i32)
    n = state.shape[2]
    ti.loop_config(block_dim=1)  # one member per task (see engine.ensure_taichi)
    for b in range(state.shape[1]):
        par = ti.cast(stats[b, ST_PARITY], ti.i32)
        n_sub = ti.cast(stats[b, ST_N_GUESS], ti.i64)
        rho_b = rho_scale
        if ti.static(full):
            if comm_on == 1:  # issue 13: the row sum bound of the member's own graph (switching)
                rho_b = dt * ccount[b, CN_ROWSUM] / scal[S_LIMIT]
        for k in range(ti.cast(ctrl[C_K_START], ti.i32), ti.cast(ctrl[C_K_END], ti.i32)):
            if stats[b, ST_FAIL] == 0.0:
                j = func_record_index(k, n_steps, rec_interval)
                final = k == n_steps
                if ti.static(full):
                    if comm_on == 1:  # issue 13: the links of step k, from the state at its start
                        for q in range(n - 1):
                            func_comm_step(Half(state, par), Half(target, par), indptr, indices,
                                           a0, cctrl, cscal, members, held, noise, deliv, ge,
                                           ccount, b, q, k, ti.select(final, 0, 1), ring)
                sub = ti.cast(0, ti.i64)
                measured = 0
                while sub < n_sub:
                    first = ti.select(sub == 0, 1, 0)
                    # issue #11: proximity of the state at t_k (once, merged as step k; a redo
                    # keeps it) and, with avoidance, the push of each later sub-step's state.
                    # Positions are copied out so that the grid has one call site (compile time)
                    if ti.static(full):
                        if scal[S_PROX] > 0.0 and (measured == 0 or (first == 0 and scal[S_AVOID] > 0.0)):
                            func_copy_positions(Half(state, par), Half(target, par), px_pos, px_tgt, b)
                            func_member_proximity(px_pos, px_tgt, px_prm, px_bucket, px_counts,
                                                  px_start, px_order, px_lists, px_pos, px_acc,
                                                  px_out, stats, b, k, 1 - measured)
                            measured = 1
                    h = dt / ti.cast(n_sub, ti.f64)
                    t = ti.cast(k, ti.f64) * dt + ti.cast(sub, ti.f64) * h  # step time (maneuver)
                    if final:
                        h = 0.0
                    rho = 0.0
                    et2 = 0.0
                    el2 = 0.0
                    umax = 0.0
                    bad = 0
                    p_src = par
                    p_dst = 1 - par
                    rho, et2, el2, umax, bad = func_pass_range(
                        Half(state, p_src), Half(state, p_dst), Half(target, p_src),
                        Half(target, p_dst), params, leader_offset, indptr, indices, a0, scal,
                        rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr, b, h, first, j,
                        0, n, px_acc, man, t, held, noise, deliv, comm_on, rec_comp, full)
                    stats[b, ST_PEAK_U] = ti.max(stats[b, ST_PEAK_U], umax)
                    redo = 0
                    if first == 1:
                        if et2 > tol2:
                            stats[b, ST_LAST_T] = ti.cast(k, ti.f64)
                        if el2 > tol2:
                            stats[b, ST_LAST_L] = ti.cast(k, ti.f64)
                        if not final:
                            n_f = ti.max(1.0, ti.ceil(rho * rho_b))
                            if not n_f <= max_sub:  # also catches a NaN rho
                                stats[b, ST_FAIL] = FAIL_SUBSTEPS
                                stats[b, ST_FAIL_STEP] = ti.cast(k, ti.f64)
                                stats[b, ST_FAIL_RHO] = rho * scal[S_ROWSUM]
                                redo = 2
                            elif ti.cast(n_f, ti.i64) != n_sub:
                                n_sub = ti.cast(n_f, ti.i64)
                                redo = 1
                            else:
                                stats[b, ST_SUB_TOTAL] += n_f
                                stats[b, ST_SUB_MAX] = ti.max(stats[b, ST_SUB_MAX], n_f)
                    if redo == 2:
                        sub = n_sub  # leave the step
                    elif redo == 0:
                        if bad != 0:
                            stats[b, ST_FAIL] = FAIL_NONFINITE
                            stats[b, ST_FAIL_STEP] = ti.cast(k, ti.f64)
                            stats[b, ST_FAIL_SUB] = ti.cast(sub, ti.f64)
                            sub = n_sub  # the bad values stay in the buffer not selected by par
                        elif final:
                            sub = n_sub
                        else:
                            par = 1 - par
                            sub += 1
        stats[b, ST_PARITY] = ti.cast(par, ti.f64)
        stats[b, ST_N_GUESS] = ti.cast(n_sub, ti.f64)


@ti.kernel
def kernel_step(
    src: state_3, dst: state_3, tsrc: state_2, tdst: state_2,
    params: f64_3, leader_offset: f64_2, indptr: i32_1, indices: i32_1, a0: f64_1,
    scal: f64_1, ctrl: i64_1, stats: f64_2,
    rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4, rec_terr: f64_3, rec_lerr: f64_3,
    px_prm: f64_1, px_bucket: i32_2, px_counts: i32_2, px_start: i32_2, px_order: i32_2,
    px_lists: i32_2, px_acc: f64_3, px_out: f64_2, px_pos: f64_3, px_tgt: f64_2,
    man: f64_1,
    cctrl: i64_1, cscal: f64_1, members: i64_1, held: f64_3, noise: f64_3, deliv: i32_2, ge: i32_2,
    ccount: f64_2, ring: f64_4,
    rec_comp: f64_4,
    full: ti.template(),
):
    """One explicit (sub-)step of h = dt / ctrl[C_SUB_N] from ``src`` to ``dst``, parallel over agents.

    The parallel loop runs over blocks of ``ctrl[C_BLOCK]`` agents; each block reduces its
    maxima locally and merges them with one atomic max per block (order-independent, so results
    do not depend on thread scheduling). Writes the pass's rho, squared observer errors and bad
    flag to stats[b, ST_RHO..ST_BAD] (zeroed by the engine), and on the first sub-step of a step
    (ctrl[C_FIRST] = 1) records step ctrl[C_K_START] where :func:`func_record_index` says. ``ctrl[C_SUB_N] = 0`` evaluates
    without advancing (the final step). ``full`` as in :func:`kernel_run_fused`.
    """
    func_step_blocks(src, dst, tsrc, tdst, params, leader_offset, indptr, indices, a0, scal, ctrl,
                     stats, rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr, px_acc, man,
                     held, noise, deliv, ti.cast(cctrl[CC_ON], ti.i32), rec_comp, full)


@ti.func
def func_step_blocks(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                     tdst: ti.template(), params: ti.template(), leader_offset: ti.template(),
                     indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                     scal: ti.template(), ctrl: ti.template(), stats: ti.template(),
                     rec_target: ti.template(), rec_agents: ti.template(), rec_u: ti.template(),
                     rec_s: ti.template(), rec_terr: ti.template(), rec_lerr: ti.template(),
                     acc: ti.template(), man: ti.template(), held: ti.template(),
                     noise: ti.template(), deliv: ti.template(), comm_on, rec_comp: ti.template(),
                     full: ti.template()):
    """The body of :func:`kernel_step` (and of ``step_plain.kernel_step_plain``): its parallel
    loop over (member, block of agents) is the kernel's outermost loop."""
    n = src.shape[1]
    first = ti.cast(ctrl[C_FIRST], ti.i32)
    j = func_record_index(ctrl[C_K_START], ctrl[C_N_STEPS], ctrl[C_REC_INTERVAL])
    h = 0.0
    if ctrl[C_SUB_N] > 0:
        h = scal[S_DT] / ti.cast(ctrl[C_SUB_N], ti.f64)
    block = ti.cast(ctrl[C_BLOCK], ti.i32)
    n_blocks = (n + block - 1) // block
    ti.loop_config(block_dim=1)  # one block of agents per task (see engine.ensure_taichi)
    for b, blk in ti.ndrange(src.shape[0], n_blocks):
        rho, et2, el2, umax, bad = func_pass_range(
            src, dst, tsrc, tdst, params, leader_offset, indptr, indices, a0, scal, rec_target,
            rec_agents, rec_u, rec_s, rec_terr, rec_lerr, b, h, first, j, blk * block,
            ti.min(n, (blk + 1) * block), acc, man, man[M_T], held, noise, deliv, comm_on,
            rec_comp, full)
        ti.atomic_max(stats[b, ST_RHO], rho)
        ti.atomic_max(stats[b, ST_MAX_ET2], et2)
        ti.atomic_max(stats[b, ST_MAX_EL2], el2)
        ti.atomic_max(stats[b, ST_PEAK_U], umax)
        ti.atomic_max(stats[b, ST_BAD], ti.cast(bad, ti.f64))
