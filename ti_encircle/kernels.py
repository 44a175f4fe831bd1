"""Taichi kernels of the explicit scheme.

Kernels (``kernel_*``) are entry points; ``func_*`` are device helpers. They hold no Python state:
every array comes in as an argument (NumPy arrays or ``ti.ndarray``), so one compiled kernel
serves every scenario of a process, whatever its size, and no SNode tree is ever allocated.
Column layouts are those of :mod:`ti_encircle.problem`; the discrete scheme is the one written out
in the README ("Numerical scheme") and mirrored, independently, by :mod:`ti_encircle.reference`.

The explicit scheme has two launch strategies, chosen by :mod:`ti_encircle.engine`:

* :func:`kernel_run_fused` advances many steps per launch. Its outermost loop runs in parallel
  over ensemble members; each member's time loop is serial inside the kernel (no launch cost per
  step: for small and medium swarms and for ensembles).
* :func:`kernel_step` advances one (sub-)step per launch, parallel over agents, reading ``src``
  and writing ``dst`` (double-buffered: the engine swaps the two, nothing is copied). For huge
  swarms.

:mod:`ti_encircle.kernels_implicit` holds the implicit scheme's kernel.

Importing this module defines the kernels but compiles nothing and does not call ``ti.init``.
"""


import os

# Taichi prints a banner on import; a CLI's output is ours (set before taichi is first imported).
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

import taichi as ti  # noqa: E402

from .problem import (  # noqa: E402
    BETA,
    COS,
    INTEGRAL,
    K1,
    K2,
    K3,
    PHI,
    PSI,
    SIGMA,
    SIN,
)

f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
f64_3 = ti.types.ndarray(dtype=ti.f64, ndim=3)
f64_4 = ti.types.ndarray(dtype=ti.f64, ndim=4)
i32_1 = ti.types.ndarray(dtype=ti.i32, ndim=1)
#: The state and target buffers of the explicit kernels: float64 or float32 (``integration.precision``;
#: Taichi compiles one instance per dtype). Arithmetic is float64 either way.
state_3 = ti.types.ndarray(ndim=3)
state_2 = ti.types.ndarray(ndim=2)
i64_1 = ti.types.ndarray(dtype=ti.i64, ndim=1)

# --- layout of the small per-run arrays ------------------------------------------------------
# ``scal`` (float64): the run's constants.
S_R, S_R_SIGN, S_DT, S_LIMIT, S_ROWSUM, S_TOL, S_IMPLICIT_TOL, S_OMEGA = 0, 1, 2, 3, 4, 5, 6, 7
N_SCAL = 8
# ``ctrl`` (int64): the step window and recording of one launch.
C_K_START, C_K_END, C_N_STEPS, C_REC_INTERVAL, C_MAX_SUB = 0, 1, 2, 3, 4
C_SUB_N, C_FIRST, C_REC_INDEX, C_BLOCK = 5, 6, 7, 8  # used by kernel_step only
C_MAX_SWEEPS, C_NEWTON_AFTER, C_NEWTON_MAX, C_CG_MAX = 9, 10, 11, 12  # implicit scheme
N_CTRL = 13
# ``stats`` (B, N_STATS) float64, per ensemble member.
ST_LAST_T, ST_LAST_L, ST_PEAK_U, ST_SUB_TOTAL, ST_SUB_MAX = 0, 1, 2, 3, 4
ST_FAIL, ST_FAIL_STEP, ST_FAIL_SUB, ST_FAIL_RHO = 5, 6, 7, 8
ST_RHO, ST_MAX_ET2, ST_MAX_EL2, ST_BAD = 9, 10, 11, 12  # results of one pass (kernel_step)
ST_PARITY, ST_N_GUESS = 13, 14  # fused loop: which buffer holds the state, last sub-step count
ST_SWEEPS_TOTAL, ST_SWEEPS_MAX, ST_UNCONVERGED, ST_UNCONVERGED_MAX = 15, 16, 17, 18  # implicit
ST_OMEGA, ST_OMEGA_CUTS, ST_NEWTON_TOTAL, ST_CG_TOTAL, ST_CG_MAX = 19, 20, 21, 22, 23  # implicit
N_STATS = 24
FAIL_NONFINITE, FAIL_SUBSTEPS = 1.0, 2.0
#: Magnitude above which a state entry counts as overflowed (the finiteness check sums a row).
OVERFLOW = 1.0e300


@ti.func
def func_sign(x):
    """sign(x) with sign(0) = 0 (docs/model.md notation)."""
    return ti.select(x > 0.0, 1.0, ti.select(x < 0.0, -1.0, 0.0))


@ti.func
def func_neighbour_sums(state: ti.template(), target: ti.template(), indptr: ti.template(),
                        indices: ti.template(), a0: ti.template(), b, i):
    """The arguments of sig^2 and sign in (9) and (16) for follower ``i`` (1..M).

    Returns a 12-vector: (9)'s z for (phi_p, phi_v, phi_a), then (16)'s for (p_hat, v_hat, a_hat):
    z_i = sum_j a_ij (o_i - o_j) + a_i0 (o_i - ref), summed over the CSR row of follower i
    (docs/model.md erratum 1: the sum runs over the neighbours j). ref is the target's state for (9),
    the leader's for (16) (their (10)). A gather: no atomics, deterministic.
    """
    q = i - 1
    z = ti.Vector.zero(ti.f64, 12)
    for e in range(indptr[q], indptr[q + 1]):
        j = indices[e] + 1
        for c in ti.static(range(12)):
            z[c] += state[b, i, PHI + c] - state[b, j, PHI + c]
    pin = a0[q]
    for c in ti.static(range(6)):
        z[c] += pin * (state[b, i, PHI + c] - target[b, c])
        z[6 + c] += pin * (state[b, i, PSI + c] - state[b, 0, c])
    return z


@ti.func
def func_stiffness(params: ti.template(), b, i, z):
    """max over levels and coordinates of 2 g |z| (g = alpha for (9), gamma for (16))."""
    rho = 0.0
    for obs in ti.static(range(2)):
        for lvl in ti.static(range(3)):
            g = params[b, i, 6 * obs + lvl]
            for c in ti.static(range(2)):
                rho = ti.max(rho, 2.0 * g * ti.abs(z[6 * obs + 2 * lvl + c]))
    return rho


@ti.func
def func_observer_errors_sq(state: ti.template(), target: ti.template(), b, i):
    """Squared (max_l ||phi_l - x_T,l||, max_l ||hat_l - x_0,l||) of follower ``i``, l = p, v, a."""
    et = 0.0
    el = 0.0
    for lvl in ti.static(range(3)):
        dx = state[b, i, PHI + 2 * lvl] - target[b, 2 * lvl]
        dy = state[b, i, PHI + 2 * lvl + 1] - target[b, 2 * lvl + 1]
        et = ti.max(et, dx * dx + dy * dy)
        dx = state[b, i, PSI + 2 * lvl] - state[b, 0, 2 * lvl]
        dy = state[b, i, PSI + 2 * lvl + 1] - state[b, 0, 2 * lvl + 1]
        el = ti.max(el, dx * dx + dy * dy)
    return et, el


@ti.func
def func_leader_errors(src: ti.template(), target: ti.template(), leader_offset: ti.template(), b):
    """The leader's errors (18), (e_p, e_v, e_a) as a 6-vector: its offset from the target less
    its slot l (cos theta0, sin theta0)."""
    e = ti.Vector.zero(ti.f64, 6)
    for c in ti.static(range(6)):
        e[c] = src[b, 0, c] - target[b, c]
    e[0] -= leader_offset[b, 0]
    e[1] -= leader_offset[b, 1]
    return e


@ti.func
def func_sliding_surface(src: ti.template(), params: ti.template(), b, i, e, c: ti.template()):
    """Coordinate c of the sliding surface (20) of agent i: (w, I, s) with the integrand
    ``w = k3 e_a + k2 e_v + k1 e_p``, the integral I so far and ``s = e_a + I``."""
    w = params[b, i, K3] * e[4 + c] + params[b, i, K2] * e[2 + c] + params[b, i, K1] * e[c]
    integral = src[b, i, INTEGRAL + c]
    return w, integral, e[4 + c] + integral


@ti.func
def func_advance_agent(src: ti.template(), dst: ti.template(), target: ti.template(),
                       params: ti.template(), leader_offset: ti.template(), scal: ti.template(),
                       b, i, z, h):
    """One explicit Euler (sub-)step of agent ``i``, reading ``src`` and writing ``dst``.

    Stages in the paper's order: observers (9), (16) (followers only), errors (18) (leader) or
    (19) (followers), sliding surface (20), control (21), dynamics (1), (3), (4). Every derivative
    is taken from ``src``. Returns (u, s, total) with u, s the 2-vectors of (21), (20) at ``src``
    and total the sum of every value written (non-finite if any of them is).
    """
    r = scal[S_R]
    total = 0.0
    e = ti.Vector.zero(ti.f64, 6)  # e_p, e_v, e_a, each (x, y)
    if i == 0:
        e = func_leader_errors(src, target, leader_offset, b)
    else:
        # (19): follower i's slot is the leader's offset from the target rotated by 2 pi i / N
        # (docs/model.md erratum 5), with both taken from the follower's own observers.
        co = params[b, i, COS]
        si = params[b, i, SIN]
        o = ti.Vector.zero(ti.f64, 12)
        for c in ti.static(range(12)):
            o[c] = src[b, i, PHI + c]
        for lvl in ti.static(range(3)):
            dx = o[6 + 2 * lvl] - o[2 * lvl]
            dy = o[6 + 2 * lvl + 1] - o[2 * lvl + 1]
            e[2 * lvl] = src[b, i, 2 * lvl] - o[2 * lvl] - (co * dx - si * dy)
            e[2 * lvl + 1] = src[b, i, 2 * lvl + 1] - o[2 * lvl + 1] - (si * dx + co * dy)
        # Observers (9) (obs = 0) and (16) (obs = 1). The acceleration level's drift is -r o_a;
        # for (16) the paper prints +r (docs/model.md erratum 2): scal[S_R_SIGN] is -1 unless the
        # printed form is asked for by name.
        for obs in ti.static(range(2)):
            drift_a = -r
            if ti.static(obs == 1):
                drift_a = scal[S_R_SIGN] * r
            for lvl in ti.static(range(3)):
                g_sig = params[b, i, 6 * obs + lvl]
                g_sgn = params[b, i, 6 * obs + BETA + lvl]
                for c in ti.static(range(2)):
                    col = 6 * obs + 2 * lvl + c
                    zc = z[col]
                    drift = 0.0
                    if ti.static(lvl < 2):
                        drift = o[col + 2]
                    else:
                        drift = drift_a * o[col]
                    # sig^2(z) = |z|^2 sign(z) = z |z|
                    new = o[col] + h * (drift - g_sig * zc * ti.abs(zc) - g_sgn * func_sign(zc))
                    dst[b, i, PHI + col] = new
                    total += new
    sigma = params[b, i, SIGMA]
    u = ti.Vector.zero(ti.f64, 2)
    s = ti.Vector.zero(ti.f64, 2)
    for c in ti.static(range(2)):
        w, integral, s[c] = func_sliding_surface(src, params, b, i, e, c)
        u[c] = e[4 + c] - w / r - sigma / r * func_sign(s[c])  # (21)
        total += func_write_dynamics(src, dst, b, i, c, u[c], integral + h * w, r, h)
    return u, s, total


@ti.func
def func_write_dynamics(src: ti.template(), dst: ti.template(), b, i, c: ti.template(), u, new_i, r, h):
    """Explicit Euler of (1), (3), (4), x' = A x + B u, for coordinate c of agent i, and the
    sliding-surface integral's new value ``new_i``; returns the sum of the values written."""
    p = src[b, i, c]
    v = src[b, i, 2 + c]
    a = src[b, i, 4 + c]
    new_p = p + h * v
    new_v = v + h * a
    new_a = a + h * (-r * a + r * u)
    dst[b, i, c] = new_p
    dst[b, i, 2 + c] = new_v
    dst[b, i, 4 + c] = new_a
    dst[b, i, INTEGRAL + c] = new_i
    return new_p + new_v + new_a + new_i


@ti.func
def func_advance_target(src: ti.template(), dst: ti.template(), scal: ti.template(), b, h):
    """One explicit Euler step of the target (2), which has no input. Returns the sum written."""
    r = scal[S_R]
    total = 0.0
    for c in ti.static(range(2)):
        p = src[b, c]
        v = src[b, 2 + c]
        a = src[b, 4 + c]
        dst[b, c] = p + h * v
        dst[b, 2 + c] = v + h * a
        dst[b, 4 + c] = a - h * r * a
        total += dst[b, c] + dst[b, 2 + c] + dst[b, 4 + c]
    return total


@ti.func
def func_record_index(k, n_steps, rec_interval):
    """Index of step k in the record arrays, or -1: steps 0, rec, 2 rec, ... and always n_steps."""
    j = ti.cast(-1, ti.i64)
    if k % rec_interval == 0:
        j = k // rec_interval
    elif k == n_steps:
        j = k // rec_interval + 1
    return j


@ti.func
def func_agent(src: ti.template(), dst: ti.template(), tsrc: ti.template(), tdst: ti.template(),
               params: ti.template(), leader_offset: ti.template(), indptr: ti.template(),
               indices: ti.template(), a0: ti.template(), scal: ti.template(),
               rec_target: ti.template(), rec_agents: ti.template(), rec_u: ti.template(),
               rec_s: ti.template(), rec_terr: ti.template(), rec_lerr: ti.template(),
               b, i, h, first, j):
    """Everything one (sub-)step does for agent ``i`` (the leader also advances the target).

    Neighbour sums (9), (16) -> stiffness -> (first sub-step of a step) observer errors and the
    record at index ``j`` (if ``j >= 0``) -> :func:`func_advance_agent`. Returns
    (rho_i, et2_i, el2_i, |u_i|_inf, bad_i) with bad_i = 1 if a written value is non-finite or
    beyond :data:`OVERFLOW`.
    """
    rho = 0.0
    et2 = 0.0
    el2 = 0.0
    z = ti.Vector.zero(ti.f64, 12)
    if i > 0:
        z = func_neighbour_sums(src, tsrc, indptr, indices, a0, b, i)
        rho = func_stiffness(params, b, i, z)
        if first == 1:
            et2, el2 = func_observer_errors_sq(src, tsrc, b, i)
            if j >= 0:
                rec_terr[b, j, i - 1] = ti.sqrt(et2)
                rec_lerr[b, j, i - 1] = ti.sqrt(el2)
    if first == 1 and j >= 0:
        for c in ti.static(range(6)):
            rec_agents[b, j, i, c] = src[b, i, c]
    u, s, total = func_advance_agent(src, dst, tsrc, params, leader_offset, scal, b, i, z, h)
    if first == 1 and j >= 0:
        for c in ti.static(range(2)):
            rec_u[b, j, i, c] = u[c]
            rec_s[b, j, i, c] = s[c]
    if i == 0:
        if first == 1 and j >= 0:
            for c in ti.static(range(6)):
                rec_target[b, j, c] = tsrc[b, c]
        total += func_advance_target(tsrc, tdst, scal, b, h)
    bad = ti.select(ti.abs(total) <= OVERFLOW, 0, 1)  # NaN fails the comparison too
    return rho, et2, el2, ti.max(ti.abs(u[0]), ti.abs(u[1])), bad


@ti.func
def func_pass_range(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                     tdst: ti.template(), params: ti.template(), leader_offset: ti.template(),
                     indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                     scal: ti.template(), rec_target: ti.template(), rec_agents: ti.template(),
                     rec_u: ti.template(), rec_s: ti.template(), rec_terr: ti.template(),
                     rec_lerr: ti.template(), b, h, first, j, i0, i1):
    """One (sub-)step of agents ``i0 <= i < i1`` of member b in turn; returns the maxima over them."""
    rho = 0.0
    et2 = 0.0
    el2 = 0.0
    umax = 0.0
    bad = 0
    for i in range(i0, i1):
        r_i, et_i, el_i, u_i, bad_i = func_agent(
            src, dst, tsrc, tdst, params, leader_offset, indptr, indices, a0, scal,
            rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr, b, i, h, first, j)
        rho = ti.max(rho, r_i)
        et2 = ti.max(et2, et_i)
        el2 = ti.max(el2, el_i)
        umax = ti.max(umax, u_i)
        bad = bad | bad_i
    return rho, et2, el2, umax, bad


@ti.kernel
def kernel_run_fused(
    state_a: state_3, state_b: state_3, target_a: state_2, target_b: state_2,
    params: f64_3, leader_offset: f64_2, indptr: i32_1, indices: i32_1, a0: f64_1,
    scal: f64_1, ctrl: i64_1, stats: f64_2,
    rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4, rec_terr: f64_3, rec_lerr: f64_3,
):
    """Advance every member over outer steps ``ctrl[C_K_START] <= k < ctrl[C_K_END]``.

    The outer loop is parallel over members b; each member's time loop is serial. The state
    alternates between the ``_a`` and ``_b`` buffers (``stats[b, ST_PARITY]`` says which holds
    it; nothing is copied). Each outer step first runs a pass with the previous step's sub-step
    count n; the pass also yields the stiffness rho of the state it started from, and if the rule
    ``n_k = max(1, ceil(dt rho rowsum / limit))`` asks for another count the pass is redone from
    the untouched buffer. n_k - 1 further sub-steps follow. Step ``k = n_steps`` is evaluated with
    h = 0 (recorded, not advanced).
    """
    dt = scal[S_DT]
    tol2 = scal[S_TOL] * scal[S_TOL]
    rho_scale = dt * scal[S_ROWSUM] / scal[S_LIMIT]
    n_steps = ctrl[C_N_STEPS]
    rec_interval = ctrl[C_REC_INTERVAL]
    max_sub = ti.cast(ctrl[C_MAX_SUB], ti.f64)
    ti.loop_config(block_dim=1)  # one member per task (see engine.ensure_taichi)
    for b in range(state_a.shape[0]):
        par = ti.cast(stats[b, ST_PARITY], ti.i32)
        n_sub = ti.cast(stats[b, ST_N_GUESS], ti.i64)
        for k in range(ti.cast(ctrl[C_K_START], ti.i32), ti.cast(ctrl[C_K_END], ti.i32)):
            if stats[b, ST_FAIL] == 0.0:
                j = func_record_index(k, n_steps, rec_interval)
                final = k == n_steps
                sub = ti.cast(0, ti.i64)
                while sub < n_sub:
                    first = ti.select(sub == 0, 1, 0)
                    h = dt / ti.cast(n_sub, ti.f64)
                    if final:
                        h = 0.0
                    rho = 0.0
                    et2 = 0.0
                    el2 = 0.0
                    umax = 0.0
                    bad = 0
                    if par == 0:
                        rho, et2, el2, umax, bad = func_pass_range(
                            state_a, state_b, target_a, target_b, params, leader_offset, indptr,
                            indices, a0, scal, rec_target, rec_agents, rec_u, rec_s, rec_terr,
                            rec_lerr, b, h, first, j, 0, state_a.shape[1])
                    else:
                        rho, et2, el2, umax, bad = func_pass_range(
                            state_b, state_a, target_b, target_a, params, leader_offset, indptr,
                            indices, a0, scal, rec_target, rec_agents, rec_u, rec_s, rec_terr,
                            rec_lerr, b, h, first, j, 0, state_a.shape[1])
                    stats[b, ST_PEAK_U] = ti.max(stats[b, ST_PEAK_U], umax)
                    redo = 0
                    if first == 1:
                        if et2 > tol2:
                            stats[b, ST_LAST_T] = ti.cast(k, ti.f64)
                        if el2 > tol2:
                            stats[b, ST_LAST_L] = ti.cast(k, ti.f64)
                        if not final:
                            n_f = ti.max(1.0, ti.ceil(rho * rho_scale))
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
):
    """One explicit (sub-)step of h = dt / ctrl[C_SUB_N] from ``src`` to ``dst``, parallel over agents.

    The parallel loop runs over blocks of ``ctrl[C_BLOCK]`` agents; each block reduces its
    maxima locally and merges them with one atomic max per block (order-independent, so results
    do not depend on thread scheduling). Writes the pass's rho, squared observer errors and bad
    flag to stats[b, ST_RHO..ST_BAD] (zeroed by the engine), and on the first sub-step of a step
    (ctrl[C_FIRST] = 1) records at ctrl[C_REC_INDEX] (if >= 0). ``ctrl[C_SUB_N] = 0`` evaluates
    without advancing (the final step).
    """
    n = src.shape[1]
    first = ti.cast(ctrl[C_FIRST], ti.i32)
    j = ctrl[C_REC_INDEX]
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
            ti.min(n, (blk + 1) * block))
        ti.atomic_max(stats[b, ST_RHO], rho)
        ti.atomic_max(stats[b, ST_MAX_ET2], et2)
        ti.atomic_max(stats[b, ST_MAX_EL2], el2)
        ti.atomic_max(stats[b, ST_PEAK_U], umax)
        ti.atomic_max(stats[b, ST_BAD], ti.cast(bad, ti.f64))
