"""Taichi kernels of the explicit scheme.

Kernels (``kernel_*``) are entry points; ``func_*`` are device helpers. They hold no Python state:
every array comes in as an argument (NumPy arrays or ``ti.ndarray``), so one compiled kernel
serves every scenario of a process, whatever its size, and no SNode tree is ever allocated.
Column layouts are those of :mod:`ti_encircle.problem`; the discrete scheme is the one written out
in the README ("Numerical scheme") and mirrored, independently, by :mod:`ti_encircle.reference`.

Two launch strategies, chosen by :mod:`ti_encircle.engine`:

* :func:`kernel_run_fused` advances many steps per launch. Its outermost loop runs in parallel
  over ensemble members; each member's time loop is serial inside the kernel (no launch cost per
  step: for small and medium swarms and for ensembles).
* :func:`kernel_step` advances one (sub-)step per launch, parallel over agents, reading ``src``
  and writing ``dst`` (double-buffered: the engine swaps the two, nothing is copied). For huge
  swarms.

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
i64_1 = ti.types.ndarray(dtype=ti.i64, ndim=1)

# --- layout of the small per-run arrays ------------------------------------------------------
# ``scal`` (float64): the run's constants.
S_R, S_R_SIGN, S_DT, S_LIMIT, S_ROWSUM, S_TOL = 0, 1, 2, 3, 4, 5
N_SCAL = 8
# ``ctrl`` (int64): the step window and recording of one launch.
C_K_START, C_K_END, C_N_STEPS, C_REC_INTERVAL, C_MAX_SUB = 0, 1, 2, 3, 4
C_SUB_N, C_FIRST, C_REC_INDEX = 5, 6, 7  # used by kernel_step only
N_CTRL = 8
# ``stats`` (B, N_STATS) float64, per ensemble member.
ST_LAST_T, ST_LAST_L, ST_PEAK_U, ST_SUB_TOTAL, ST_SUB_MAX = 0, 1, 2, 3, 4
ST_FAIL, ST_FAIL_STEP, ST_FAIL_KEY, ST_FAIL_SUB, ST_FAIL_RHO, ST_RHO = 5, 6, 7, 8, 9, 10
N_STATS = 12
FAIL_NONFINITE, FAIL_SUBSTEPS = 1.0, 2.0
#: ``ST_FAIL_KEY`` encodes agent * KEY_STRIDE + column (column 20..25: the target's 6 entries).
KEY_STRIDE = 32
KEY_NONE = 1.0e18


@ti.func
def func_sign(x):
    """sign(x) with sign(0) = 0 (NOTES.md notation)."""
    return ti.select(x > 0.0, 1.0, ti.select(x < 0.0, -1.0, 0.0))


@ti.func
def func_is_bad(x) -> ti.i32:
    """1 if x is NaN or infinite (written so that it survives without fast-math)."""
    return ti.select(ti.abs(x) <= 1.7e308, 0, 1)


@ti.func
def func_neighbour_sums(state: ti.template(), target: ti.template(), indptr: ti.template(), indices: ti.template(), a0: ti.template(), b, i):
    """The arguments of sig^2 and sign in (9) and (16) for follower ``i`` (1..M).

    Returns a 12-vector: (9)'s z for (phi_p, phi_v, phi_a), then (16)'s for (p_hat, v_hat, a_hat):
    z_i = sum_j a_ij (o_i - o_j) + a_i0 (o_i - ref), summed over the CSR row of follower i
    (NOTES.md erratum 1: the sum runs over the neighbours j). ref is the target's state for (9),
    the leader's for (16) (their (10)).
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
def func_observer_errors(state: ti.template(), target: ti.template(), b, i):
    """(max_l ||phi_l - x_T,l||, max_l ||hat_l - x_0,l||) of follower ``i`` over the levels p, v, a."""
    et = 0.0
    el = 0.0
    for lvl in ti.static(range(3)):
        dx = state[b, i, PHI + 2 * lvl] - target[b, 2 * lvl]
        dy = state[b, i, PHI + 2 * lvl + 1] - target[b, 2 * lvl + 1]
        et = ti.max(et, ti.sqrt(dx * dx + dy * dy))
        dx = state[b, i, PSI + 2 * lvl] - state[b, 0, 2 * lvl]
        dy = state[b, i, PSI + 2 * lvl + 1] - state[b, 0, 2 * lvl + 1]
        el = ti.max(el, ti.sqrt(dx * dx + dy * dy))
    return et, el


@ti.func
def func_advance_agent(src: ti.template(), dst: ti.template(), target: ti.template(), params: ti.template(), leader_offset: ti.template(), scal: ti.template(), b, i, z, h):
    """One explicit Euler (sub-)step of agent ``i``, reading ``src`` and writing ``dst``.

    Stages in the paper's order: observers (9), (16) (followers only), errors (18) (leader) or
    (19) (followers), sliding surface (20), control (21), dynamics (1), (3), (4). Every derivative
    is taken from ``src``; ``src`` may be ``dst`` because agent ``i`` reads only its own row, the
    leader's row 0 and the target (and the engine advances the target after all agents and has
    computed ``z`` beforehand). Returns (u, s, bad) with u, s 2-vectors of (21), (20) at ``src``
    and bad = the first non-finite column written, or -1.
    """
    r = scal[S_R]
    e = ti.Vector.zero(ti.f64, 6)  # e_p, e_v, e_a, each (x, y)
    if i == 0:  # (18): the leader's offset from the target is its slot l (cos theta0, sin theta0)
        for c in ti.static(range(6)):
            e[c] = src[b, 0, c] - target[b, c]
        e[0] -= leader_offset[b, 0]
        e[1] -= leader_offset[b, 1]
    else:
        # (19): follower i's slot is the leader's offset from the target rotated by 2 pi i / N
        # (NOTES.md erratum 5), with both taken from the follower's own observers.
        co = params[b, i, COS]
        si = params[b, i, SIN]
        for lvl in ti.static(range(3)):
            phx = src[b, i, PHI + 2 * lvl]
            phy = src[b, i, PHI + 2 * lvl + 1]
            dx = src[b, i, PSI + 2 * lvl] - phx
            dy = src[b, i, PSI + 2 * lvl + 1] - phy
            e[2 * lvl] = src[b, i, 2 * lvl] - phx - (co * dx - si * dy)
            e[2 * lvl + 1] = src[b, i, 2 * lvl + 1] - phy - (si * dx + co * dy)
    bad = -1
    if i > 0:
        # Observers (9) (obs = 0) and (16) (obs = 1). The acceleration level's drift is -r o_a;
        # for (16) the paper prints +r (NOTES.md erratum 2): scal[S_R_SIGN] is -1 unless the
        # printed form is asked for by name.
        o = ti.Vector.zero(ti.f64, 12)
        for c in ti.static(range(12)):
            o[c] = src[b, i, PHI + c]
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
                    new = o[col] + h * (drift - g_sig * zc * ti.abs(zc) - g_sgn * func_sign(zc))
                    dst[b, i, PHI + col] = new
                    if func_is_bad(new) and bad < 0:
                        bad = PHI + col
    k1 = params[b, i, K1]
    k2 = params[b, i, K2]
    k3 = params[b, i, K3]
    sigma = params[b, i, SIGMA]
    u = ti.Vector.zero(ti.f64, 2)
    s = ti.Vector.zero(ti.f64, 2)
    for c in ti.static(range(2)):
        w = k3 * e[4 + c] + k2 * e[2 + c] + k1 * e[c]
        s[c] = e[4 + c] + src[b, i, INTEGRAL + c]  # (20)
        u[c] = e[4 + c] - w / r - sigma / r * func_sign(s[c])  # (21)
        p = src[b, i, c]
        v = src[b, i, 2 + c]
        a = src[b, i, 4 + c]
        new_p = p + h * v  # (1), (3), (4): x' = A x + B u
        new_v = v + h * a
        new_a = a + h * (-r * a + r * u[c])
        new_i = src[b, i, INTEGRAL + c] + h * w  # d/dt of the integral in (20)
        dst[b, i, c] = new_p
        dst[b, i, 2 + c] = new_v
        dst[b, i, 4 + c] = new_a
        dst[b, i, INTEGRAL + c] = new_i
        if bad < 0:
            if func_is_bad(new_p):
                bad = c
            elif func_is_bad(new_v):
                bad = 2 + c
            elif func_is_bad(new_a):
                bad = 4 + c
            elif func_is_bad(new_i):
                bad = INTEGRAL + c
    return u, s, bad


@ti.func
def func_advance_target(src: ti.template(), dst: ti.template(), scal: ti.template(), b, h) -> ti.i32:
    """One explicit Euler step of the target (2), which has no input. Returns the bad column or -1."""
    r = scal[S_R]
    bad = -1
    for c in ti.static(range(2)):
        p = src[b, c]
        v = src[b, 2 + c]
        a = src[b, 4 + c]
        dst[b, c] = p + h * v
        dst[b, 2 + c] = v + h * a
        dst[b, 4 + c] = a - h * r * a
        if func_is_bad(dst[b, c]) or func_is_bad(dst[b, 2 + c]) or func_is_bad(dst[b, 4 + c]):
            bad = c
    return bad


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
def func_store_record(
    rec_agents: ti.template(), rec_u: ti.template(), rec_s: ti.template(), src: ti.template(),
    b, j, i, u, s, with_state: ti.template(),
):
    """Record u and s of agent i at record index j, and its state from ``src`` if ``with_state``."""
    if ti.static(with_state):
        for c in ti.static(range(6)):
            rec_agents[b, j, i, c] = src[b, i, c]
    for c in ti.static(range(2)):
        rec_u[b, j, i, c] = u[c]
        rec_s[b, j, i, c] = s[c]


@ti.func
def func_fail(stats: ti.template(), b, code, k, key, sub, rho):
    if stats[b, ST_FAIL] == 0.0:
        stats[b, ST_FAIL] = code
        stats[b, ST_FAIL_STEP] = ti.cast(k, ti.f64)
        stats[b, ST_FAIL_SUB] = ti.cast(sub, ti.f64)
        stats[b, ST_FAIL_RHO] = rho
    ti.atomic_min(stats[b, ST_FAIL_KEY], key)


@ti.kernel
def kernel_run_fused(
    state: f64_3,
    target: f64_2,
    zbuf: f64_3,
    params: f64_3,
    leader_offset: f64_2,
    indptr: i32_1,
    indices: i32_1,
    a0: f64_1,
    scal: f64_1,
    ctrl: i64_1,
    stats: f64_2,
    rec_target: f64_3,
    rec_agents: f64_4,
    rec_u: f64_4,
    rec_s: f64_4,
    rec_terr: f64_3,
    rec_lerr: f64_3,
):
    """Advance every member over outer steps ``ctrl[C_K_START] <= k < ctrl[C_K_END]``, in place.

    The outer loop is parallel over members b; each member's time loop is serial. For each outer
    step: the neighbour sums of (9), (16) of all followers go to ``zbuf`` (B, M, 12) together with
    the stiffness rho; ``n_k = max(1, ceil(dt rho rowsum / limit))`` explicit sub-steps of
    ``dt / n_k`` follow, each from freshly gathered sums. Step ``k = n_steps`` is evaluated with
    h = 0 (recorded, not advanced). Records, settling and peak statistics as in the README.
    """
    n_b = state.shape[0]
    n = state.shape[1]
    dt = scal[S_DT]
    tol = scal[S_TOL]
    rho_scale = scal[S_ROWSUM] / scal[S_LIMIT]
    n_steps = ctrl[C_N_STEPS]
    rec_interval = ctrl[C_REC_INTERVAL]
    max_sub = ctrl[C_MAX_SUB]
    for b in range(n_b):
        for k in range(ti.cast(ctrl[C_K_START], ti.i32), ti.cast(ctrl[C_K_END], ti.i32)):
            if stats[b, ST_FAIL] == 0.0:
                j = func_record_index(k, n_steps, rec_interval)
                n_sub = ti.cast(1, ti.i64)
                sub = ti.cast(0, ti.i64)
                while sub < n_sub:
                    rho = 0.0
                    max_et = 0.0
                    max_el = 0.0
                    for i in range(1, n):
                        z = func_neighbour_sums(state, target, indptr, indices, a0, b, i)
                        for c in ti.static(range(12)):
                            zbuf[b, i - 1, c] = z[c]
                        rho = ti.max(rho, func_stiffness(params, b, i, z))
                        if sub == 0:
                            et, el = func_observer_errors(state, target, b, i)
                            max_et = ti.max(max_et, et)
                            max_el = ti.max(max_el, el)
                            if j >= 0:
                                rec_terr[b, j, i - 1] = et
                                rec_lerr[b, j, i - 1] = el
                    h = 0.0
                    if sub == 0:
                        stats[b, ST_RHO] = rho
                        if max_et > tol:
                            stats[b, ST_LAST_T] = ti.cast(k, ti.f64)
                        if max_el > tol:
                            stats[b, ST_LAST_L] = ti.cast(k, ti.f64)
                        if j >= 0:
                            for c in ti.static(range(6)):
                                rec_target[b, j, c] = target[b, c]
                        if k < n_steps:
                            n_f = ti.max(1.0, ti.ceil(dt * rho * rho_scale))
                            if not n_f <= ti.cast(max_sub, ti.f64):  # also catches a NaN rho
                                func_fail(stats, b, FAIL_SUBSTEPS, k, KEY_NONE, 0, rho * scal[S_ROWSUM])
                                n_sub = ti.cast(0, ti.i64)  # leaves the while loop
                            else:
                                n_sub = ti.cast(n_f, ti.i64)
                                stats[b, ST_SUB_TOTAL] += ti.cast(n_sub, ti.f64)
                                stats[b, ST_SUB_MAX] = ti.max(stats[b, ST_SUB_MAX], ti.cast(n_sub, ti.f64))
                    if n_sub > 0:
                        if k < n_steps:
                            h = dt / ti.cast(n_sub, ti.f64)
                        peak = stats[b, ST_PEAK_U]
                        bad_key = KEY_NONE
                        for i in range(n):
                            z = ti.Vector.zero(ti.f64, 12)
                            if i > 0:
                                for c in ti.static(range(12)):
                                    z[c] = zbuf[b, i - 1, c]
                            if sub == 0 and j >= 0:  # the state of step k, before it advances
                                for c in ti.static(range(6)):
                                    rec_agents[b, j, i, c] = state[b, i, c]
                            u, s, bad = func_advance_agent(
                                state, state, target, params, leader_offset, scal, b, i, z, h
                            )
                            peak = ti.max(peak, ti.max(ti.abs(u[0]), ti.abs(u[1])))
                            if sub == 0 and j >= 0:
                                func_store_record(rec_agents, rec_u, rec_s, state, b, j, i, u, s, False)
                            if bad >= 0 and bad_key == KEY_NONE:
                                bad_key = ti.cast(i * KEY_STRIDE + bad, ti.f64)
                        bad_t = func_advance_target(target, target, scal, b, h)
                        if bad_t >= 0 and bad_key == KEY_NONE:
                            bad_key = ti.cast(20 + bad_t, ti.f64)
                        stats[b, ST_PEAK_U] = peak
                        if bad_key != KEY_NONE:
                            func_fail(stats, b, FAIL_NONFINITE, k, bad_key, sub, 0.0)
                            n_sub = ti.cast(0, ti.i64)
                    sub += 1


@ti.kernel
def kernel_step(
    src: f64_3,
    dst: f64_3,
    tsrc: f64_2,
    tdst: f64_2,
    params: f64_3,
    leader_offset: f64_2,
    indptr: i32_1,
    indices: i32_1,
    a0: f64_1,
    scal: f64_1,
    ctrl: i64_1,
    stats: f64_2,
    rec_target: f64_3,
    rec_agents: f64_4,
    rec_u: f64_4,
    rec_s: f64_4,
    rec_terr: f64_3,
    rec_lerr: f64_3,
):
    """One explicit (sub-)step of h = dt / ctrl[C_SUB_N] from ``src`` to ``dst``, parallel over agents.

    Step k = ctrl[C_K_START]. On the first sub-step of a step (ctrl[C_FIRST] = 1) it also records
    (when ctrl[C_REC_INDEX] >= 0), updates the settling statistics and writes the stiffness rho of
    ``src`` to stats[b, ST_RHO], from which the engine checks that the sub-step count it guessed
    is the one the rule asks for (and redoes the step from the untouched ``src`` if not).
    ``ctrl[C_SUB_N] = 0`` evaluates without advancing (the final step). Reductions are maxima
    (atomic max is order-independent), so results do not depend on thread scheduling.
    """
    n_b = src.shape[0]
    n = src.shape[1]
    k = ctrl[C_K_START]
    first = ctrl[C_FIRST]
    j = ctrl[C_REC_INDEX]
    h = 0.0
    if ctrl[C_SUB_N] > 0:
        h = scal[S_DT] / ti.cast(ctrl[C_SUB_N], ti.f64)
    tol = scal[S_TOL]
    for b, i in ti.ndrange(n_b, n):
        z = ti.Vector.zero(ti.f64, 12)
        if i > 0:
            z = func_neighbour_sums(src, tsrc, indptr, indices, a0, b, i)
            if first == 1:
                ti.atomic_max(stats[b, ST_RHO], func_stiffness(params, b, i, z))
                et, el = func_observer_errors(src, tsrc, b, i)
                if et > tol:
                    ti.atomic_max(stats[b, ST_LAST_T], ti.cast(k, ti.f64))
                if el > tol:
                    ti.atomic_max(stats[b, ST_LAST_L], ti.cast(k, ti.f64))
                if j >= 0:
                    rec_terr[b, j, i - 1] = et
                    rec_lerr[b, j, i - 1] = el
        u, s, bad = func_advance_agent(src, dst, tsrc, params, leader_offset, scal, b, i, z, h)
        ti.atomic_max(stats[b, ST_PEAK_U], ti.max(ti.abs(u[0]), ti.abs(u[1])))
        if first == 1 and j >= 0:
            func_store_record(rec_agents, rec_u, rec_s, src, b, j, i, u, s, True)
        if bad >= 0:
            func_fail(stats, b, FAIL_NONFINITE, k, ti.cast(i * KEY_STRIDE + bad, ti.f64), 0, 0.0)
        if i == 0:
            if first == 1 and j >= 0:
                for c in ti.static(range(6)):
                    rec_target[b, j, c] = tsrc[b, c]
            bad_t = func_advance_target(tsrc, tdst, scal, b, h)
            if bad_t >= 0:
                func_fail(stats, b, FAIL_NONFINITE, k, ti.cast(20 + bad_t, ti.f64), 0, 0.0)
