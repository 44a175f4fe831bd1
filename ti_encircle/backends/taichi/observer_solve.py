"""Device helpers that solve the implicit observer step of (9) and (16) (``scheme: implicit``).

For every observer column (12 of them: p, v, a of the target observer (9) and of the leader
observer (16), x and y) one implicit step is the inclusion, over the M followers at once,

    o + h (g1 sig^2(z) + g2 Sgn(z)) ∋ w,   z = H o - c,

with H = L + diag(a_i0), c = a_.0 ref+ and w the explicit predictor (below, ``cc_i`` is the
sum over follower i's neighbours plus its own pinning term, ``sum_j o_j + a_i0 ref+``). It is strongly monotone and
has one solution (docs/model.md, "Numerics"). Two solvers share one convergence test, a Gauss-Seidel
sweep that moves no value by more than ``tol``, so both stop at the same solution:

* :func:`func_observer_sweep`, an over-relaxed Gauss-Seidel sweep of the closed-form update of one
  follower with its neighbours held (a dead zone, then a root). Cheap and enough when the leader is
  heard by many followers. Its rate is about 1 - lambda_min(H) / max H_ii, so with one pinned
  follower on a long ring (lambda_min ~ 1 / M^2) it needs O(M^2) sweeps, and over-relaxation,
  which would cut that to O(M), can cycle on the non-smooth update (measured: a ring of 64 pinned
  once at omega = 1.84 never converged in some steps). Before a step's first Newton step, the
  engine halves omega - 1 whenever 25 sweeps fail to shrink the change (in practice with
  ``implicit_solver: gauss_seidel``; with ``newton_cg`` Newton starts after 8 sweeps and the
  sweeps between its steps run at omega = 1).
* :func:`func_newton_cg`, a damped semismooth Newton step on the fixed-point equation o = T(o) of
  those one-follower updates (T applied to all followers at once). With each follower's local
  root z^_i (dead: 0), its row is linearised: a dead row keeps ``(H o)_i = c_i`` and a live row
  becomes ``(H o - c)_i + D_i o_i = z^_i + D_i (w_i - h F(z^_i))``, ``D_i = 1 / (2 h g1 |z^_i|)``
  (exactly the generalised Jacobian of T, rows scaled), so the Newton system ``(H + D) o = rhs``
  is symmetric positive definite. Conjugate gradients with an SSOR preconditioner solve it to
  below a tenth of ``tol``, the 12 columns in lockstep; a column whose fixed-point residual
  max |T(o) - o| did not shrink takes half the step (up to :data:`MAX_HALVINGS` times). CG
  needs O(sqrt(kappa)) = O(M) iterations where the sweeps need O(M^2), and the set of dead rows
  settles within a few steps. The engine runs it after the first sweeps of a step, alternating
  with plain (omega = 1) sweeps, which also test convergence.

Work arrays: ``work[b, i, 12 q + c]`` holds, for column c, D (q = 0), the CG residual r (1), the
search direction p (2), A p (3), the values before the step (4) and the preconditioned residual
(5); row 0 (the leader's, unused otherwise) holds each column's CG flag and r.z.
"""

import taichi as ti

from ...problem.build import BETA, PHI
from .stages import func_observer_drift, func_reference_state, func_sign

#: The Newton step's D_i is capped here. With a huge D_i the row's step is just its one-follower
#: update, T_i - o_i: the follower moves to its own root, cut off from its neighbours' steps.
D_MAX = 1.0e12
W_D, W_R, W_P, W_AP, W_O, W_Z = 0, 12, 24, 36, 48, 60  # D, r, p, A p, o_old, M^-1 r in ``work``
S_RUN, S_RZ = 0, 12  # per-column CG flags and r.z, in the leader's row (0) of ``work``
N_WORK = 72
#: Halvings of a Newton step that does not shrink the fixed-point residual.
MAX_HALVINGS = 6


@ti.func
def func_local_root(q, d, h, g1, g2):
    """z of one follower's inclusion with its neighbours held: with ``q = w - cc_i / d`` and
    ``m = d (|q| - h g2)``, 0 if m <= 0 (the sign's dead zone), else
    ``sign(q) 2 m / (1 + sqrt(1 + 4 d h g1 m))``."""
    m = d * (ti.abs(q) - h * g2)
    z = 0.0
    if m > 0.0:
        z = func_sign(q) * 2.0 * m / (1.0 + ti.sqrt(1.0 + 4.0 * d * h * g1 * m))
    return z


@ti.func
def func_local_update(src: ti.template(), dst: ti.template(), tdst: ti.template(),
                      params: ti.template(), r, r_sign, b, i, c, acc_c, pin, d, h):
    """Follower i's one-follower update in column c, its neighbours held (their values sum to
    ``acc_c``): returns (w, g1, g2, cc, z) with the predictor w, the level's gains g1 (sig^2)
    and g2 (sign), ``cc = acc_c + a_i0 ref+`` (ref+ from :func:`.stages.func_reference_state`
    at the new target and leader) and the local root z (:func:`func_local_root`); the update is
    ``T_i = (z + cc) / d``. ``c`` is a run-time column index (one copy of the code for all 12)."""
    ref = func_reference_state(tdst, dst, b, c)
    w = src[b, i, PHI + c] + h * func_observer_drift(src, r, r_sign, b, i, c)
    g1 = params[b, i, 6 * (c // 6) + (c % 6) // 2]
    g2 = params[b, i, 6 * (c // 6) + BETA + (c % 6) // 2]
    cc = acc_c + pin * ref
    z = func_local_root(w - cc / d, d, h, g1, g2)
    return w, g1, g2, cc, z


@ti.func
def func_neighbour_column_sums(dst: ti.template(), indptr: ti.template(), indices: ti.template(),
                               b, i, base: ti.template(), arr: ti.template()):
    """Sums over follower i's neighbours j of ``arr[b, j, base + c]``, c = 0..11, and deg_i."""
    acc = ti.Vector.zero(ti.f64, 12)
    start = indptr[i - 1]
    end = indptr[i]
    for e in range(start, end):
        j = indices[e] + 1
        for c in range(12):
            acc[c] += arr[b, j, base + c]
    return acc, ti.cast(end - start, ti.f64)


@ti.func
def func_observer_pass(src: ti.template(), dst: ti.template(), tdst: ti.template(),
                       params: ti.template(), indptr: ti.template(), indices: ti.template(),
                       a0: ti.template(), r, r_sign, b, h, omega, cols, write: ti.template()):
    """One pass, in follower order, of the one-follower update T over the columns with
    ``cols[c] == 1``; returns per column the largest change (0 elsewhere).

    Follower i, its neighbours at their latest values, solves ``o + h (g1 sig^2(z) + g2 Sgn(z)) ∋
    w``, ``z = d o - cc`` with ``d = deg_i + a_i0 = H_ii`` and ``cc = sum_j o_j + a_i0 ref+``: z from
    :func:`func_local_root` with ``q = w - cc / d``, then ``T_i = (z + cc) / d``. With ``write``
    the pass is a Gauss-Seidel sweep over-relaxed by ``omega`` (``o_i += omega (T_i - o_i)``,
    in place); without, it only measures the fixed-point residual ``max_i |T_i(o) - o_i|`` of
    the current values (Jacobi: 0 at the solution).
    """
    res = ti.Vector.zero(ti.f64, 12)
    for i in range(1, dst.shape[1]):
        acc, deg = func_neighbour_column_sums(dst, indptr, indices, b, i, PHI, dst)
        pin = a0[i - 1]
        d = deg + pin
        for c in range(12):  # run-time column loop: one copy of the update, not twelve
            if cols[c] == 1:
                _w, _g1, _g2, cc, z = func_local_update(src, dst, tdst, params, r, r_sign, b, i,
                                                        c, acc[c], pin, d, h)
                old = dst[b, i, PHI + c]
                if ti.static(write):
                    new = old + omega * ((z + cc) / d - old)
                    res[c] = ti.max(res[c], ti.abs(new - old))
                    dst[b, i, PHI + c] = new
                else:
                    res[c] = ti.max(res[c], ti.abs((z + cc) / d - old))
    return res


@ti.func
def func_observer_sweep(src: ti.template(), dst: ti.template(), tdst: ti.template(),
                        params: ti.template(), indptr: ti.template(), indices: ti.template(),
                        a0: ti.template(), r, r_sign, b, h, omega, active):
    """One Gauss-Seidel sweep (:func:`func_observer_pass`) over the ``active`` columns; returns
    the largest change."""
    res = func_observer_pass(src, dst, tdst, params, indptr, indices, a0, r, r_sign, b, h, omega,
                             active, True)
    return res.max()


@ti.func
def func_ssor_apply(work: ti.template(), indptr: ti.template(), indices: ti.template(),
                    a0: ti.template(), b, n, omega):
    """``work[z] = M^-1 work[r]`` for the SSOR preconditioner of A = H + D (the columns that run,
    ``work[b, 0, S_RUN + c] == 1``): M = (Δ + ω L) Δ^-1 (Δ + ω U) / (ω (2 - ω)), Δ = diag(A),
    L and U its strict lower and upper parts (-a_ij), by a forward and a backward substitution."""
    scale = omega * (2.0 - omega)
    for i in range(1, n):  # (Δ + ω L) u = ω (2 - ω) r
        dg = ti.cast(indptr[i] - indptr[i - 1], ti.f64) + a0[i - 1]
        for c in range(12):
            if work[b, 0, S_RUN + c] == 1.0:
                acc = 0.0
                for e in range(indptr[i - 1], indptr[i]):
                    j = indices[e] + 1
                    if j < i:
                        acc += work[b, j, W_Z + c]
                work[b, i, W_Z + c] = (scale * work[b, i, W_R + c] + omega * acc) / (dg + work[b, i, W_D + c])
    for k in range(n - 1):  # (Δ + ω U) z = Δ u
        i = n - 1 - k
        dg = ti.cast(indptr[i] - indptr[i - 1], ti.f64) + a0[i - 1]
        for c in range(12):
            if work[b, 0, S_RUN + c] == 1.0:
                acc = 0.0
                for e in range(indptr[i - 1], indptr[i]):
                    j = indices[e] + 1
                    if j > i:
                        acc += work[b, j, W_Z + c]
                work[b, i, W_Z + c] += omega * acc / (dg + work[b, i, W_D + c])


@ti.func
def func_cg(dst: ti.template(), indptr: ti.template(), indices: ti.template(), a0: ti.template(),
            work: ti.template(), b, tol, max_iter, omega):
    """SSOR-preconditioned CG on ``(H + D) o = rhs`` for the columns c that run, all in lockstep,
    from ``o = dst[b, :, PHI + c]`` and its residual ``work[r]``; a column stops when
    ``max_i |r_i| / (H + D)_ii <= tol``. Column loops are dynamic (they index arrays only), which
    keeps the kernel's compile time down. Per-column scalars live in the leader's unused row of
    ``work``. Returns the iterations taken."""
    n = dst.shape[1]
    func_ssor_apply(work, indptr, indices, a0, b, n, omega)
    for c in range(12):
        if work[b, 0, S_RUN + c] == 1.0:
            rz = 0.0
            for i in range(1, n):
                zc = work[b, i, W_Z + c]
                work[b, i, W_P + c] = zc
                rz += work[b, i, W_R + c] * zc
            work[b, 0, S_RZ + c] = rz
    it = 0
    n_run = 1
    while n_run > 0 and it < max_iter:
        n_run = 0
        for c in range(12):
            if work[b, 0, S_RUN + c] == 1.0:
                pap = 0.0
                for i in range(1, n):
                    d = ti.cast(indptr[i] - indptr[i - 1], ti.f64) + a0[i - 1]
                    acc = 0.0
                    for e in range(indptr[i - 1], indptr[i]):
                        acc += work[b, indices[e] + 1, W_P + c]
                    p = work[b, i, W_P + c]
                    ap = (d + work[b, i, W_D + c]) * p - acc
                    work[b, i, W_AP + c] = ap
                    pap += p * ap
                zmax = 0.0
                if pap > 0.0:
                    alpha = work[b, 0, S_RZ + c] / pap
                    for i in range(1, n):
                        d = ti.cast(indptr[i] - indptr[i - 1], ti.f64) + a0[i - 1]
                        dst[b, i, PHI + c] += alpha * work[b, i, W_P + c]
                        res = work[b, i, W_R + c] - alpha * work[b, i, W_AP + c]
                        work[b, i, W_R + c] = res
                        zmax = ti.max(zmax, ti.abs(res / (d + work[b, i, W_D + c])))
                if zmax <= tol or pap <= 0.0:
                    work[b, 0, S_RUN + c] = 0.0
                else:
                    n_run += 1
        if n_run > 0:
            func_ssor_apply(work, indptr, indices, a0, b, n, omega)
            for c in range(12):
                if work[b, 0, S_RUN + c] == 1.0:
                    rz_new = 0.0
                    for i in range(1, n):
                        rz_new += work[b, i, W_R + c] * work[b, i, W_Z + c]
                    rz = work[b, 0, S_RZ + c]
                    if rz <= 0.0:
                        work[b, 0, S_RUN + c] = 0.0
                    else:
                        beta = rz_new / rz
                        work[b, 0, S_RZ + c] = rz_new
                        for i in range(1, n):
                            work[b, i, W_P + c] = work[b, i, W_Z + c] + beta * work[b, i, W_P + c]
        it += 1
    return it


@ti.func
def func_newton_cg(src: ti.template(), dst: ti.template(), tdst: ti.template(),
                   params: ti.template(), indptr: ti.template(), indices: ti.template(),
                   a0: ti.template(), work: ti.template(), r, r_sign, b, h, tol, max_iter, omega,
                   active):
    """One damped semismooth Newton step on the ``active`` columns (see the module docstring):
    linearise, solve by :func:`func_cg`, then halve the step of a column while its fixed-point
    residual (:func:`func_observer_pass` without writing) does not shrink. Writes the new values into
    ``dst``; returns the CG iterations taken, or -1 where no column needed a step."""
    n = dst.shape[1]
    # 1. linearise at each follower's local root (held neighbours): D and the residual
    #    r = rhs - (H + D) o, which is z^_i - z_i + D_i (w_i - h F(z^_i) - o_i) for a live row.
    merit0 = ti.Vector.zero(ti.f64, 12)
    run = ti.Vector([0 for _ in ti.static(range(12))])
    for i in range(1, n):
        acc, deg = func_neighbour_column_sums(dst, indptr, indices, b, i, PHI, dst)
        pin = a0[i - 1]
        d = deg + pin
        for c in range(12):  # run-time column loop (compile time)
            if active[c] == 1:
                w, g1, g2, cc, zl = func_local_update(src, dst, tdst, params, r, r_sign, b, i, c,
                                                      acc[c], pin, d, h)
                o = dst[b, i, PHI + c]
                dd = 0.0
                res = cc - d * o  # dead row: rhs - H o = c_i - (H o)_i
                if zl != 0.0:
                    dd = ti.min(D_MAX, 1.0 / (2.0 * h * g1 * ti.abs(zl)))
                    fz = g1 * zl * ti.abs(zl) + g2 * func_sign(zl)
                    res += zl + dd * (w - h * fz - o)
                merit0[c] = ti.max(merit0[c], ti.abs((zl + cc) / d - o))
                work[b, i, W_O + c] = o
                work[b, i, W_D + c] = dd
                work[b, i, W_R + c] = res
                if ti.abs(res / (d + dd)) > tol:
                    run[c] = 1
    n_run = 0
    for c in ti.static(range(12)):
        work[b, 0, S_RUN + c] = ti.cast(run[c], ti.f64)
        n_run += run[c]
    it = -1  # no column needs a step
    if n_run > 0:
        # 2. the Newton system by CG
        it = func_cg(dst, indptr, indices, a0, work, b, tol, max_iter, omega)
        # 3. damping: a column whose fixed-point residual did not shrink takes half the step, and so on
        back = run  # a column that needed no CG step has nothing to damp
        for _ in range(MAX_HALVINGS):
            merit = func_observer_pass(src, dst, tdst, params, indptr, indices, a0, r, r_sign,
                                       b, h, 1.0, back, False)
            n_back = 0
            for c in range(12):
                if back[c] == 1:
                    if merit[c] < merit0[c]:
                        back[c] = 0
                    else:
                        n_back += 1
            if n_back == 0:
                break
            for i in range(1, n):
                for c in range(12):
                    if back[c] == 1:
                        old = work[b, i, W_O + c]
                        dst[b, i, PHI + c] = old + 0.5 * (dst[b, i, PHI + c] - old)
    return it
