"""The implicit observer solve of (9) and (16) parallel over agents: Newton-CG by blocks.

The same inclusion as :mod:`.observer_solve` (``o + h (g1 sig^2(z) + g2 Sgn(z)) ∋ w``, ``z = H o - c``,
the 12 columns of one ensemble member at once), solved by the same damped semismooth Newton step
(:func:`.observer_solve.func_newton_cg`: linearise each follower's one-follower update at its local
root, ``(H + D) o = rhs``, halve a column's step while its fixed-point residual does not shrink),
but as kernels whose outermost, parallel loop runs over blocks of :data:`BLOCK` consecutive
followers, so that one swarm uses every core:

* :func:`kernel_linearise` evaluates the one-follower updates T at the current values: the
  Newton system's D and residual, and per column the fixed-point residual ``max_i |T_i(o) - o_i|``,
  which is this solver's convergence test (a Jacobi pass that moves nothing; the member-parallel
  kernel's test is a Gauss-Seidel sweep; both stop within ``tol`` of the one solution);
* :func:`kernel_cg_start` and :func:`kernel_cg_iterations` are preconditioned conjugate gradients,
  :data:`CG_PER_LAUNCH` iterations a launch, their matrix-vector products, dot products and vector
  updates loops over blocks, each dot product summed per block and then over blocks in block order
  (deterministic, whatever the number of threads);
* :func:`kernel_damping` is one check of the line search: the fixed-point residual at the new
  values, and half the step for every column where it did not shrink.

The preconditioner is block Jacobi with one symmetric Gauss-Seidel (SSOR, omega = 1) pass inside
each block: the graph Laplacian's couplings between followers of the same block are kept, those
across blocks dropped. On a ring or a path (neighbours of consecutive numbers) it is nearly the
global SSOR of the member-parallel solver; with a block of one follower it would be Jacobi. It
needs no set-up, so nothing is rebuilt when the pinned set or a switching graph changes.

Scalars of the solve live in ``sc`` (float64, :data:`SC_WIDTH`): per column the flags and values
at the offsets ``A_*``, and the counters at ``S_*``; partial sums per block in ``part``
(n_blocks, 24). Work vectors in ``work[b, i, 12 q + c]`` as :mod:`.observer_solve` (``W_*``).
"""

import taichi as ti

from ...problem.build import PHI
from .layout import SCAL, f64_1, f64_2, f64_3, i32_1
from .observer_solve import (D_MAX, W_AP, W_D, W_O, W_P, W_R, W_Z, func_local_update,
                             func_neighbour_column_sums)
from .stages import func_sign

#: Followers per block: the unit of parallel work and of the block preconditioner.
BLOCK = 256
#: CG iterations per launch of :func:`kernel_cg_iterations` (each checks whether any column runs).
CG_PER_LAUNCH = 4
#: Offsets of the per-column entries in ``sc``: active column, needs a Newton step (the
#: damping's columns), CG still running, r.z, alpha or beta, fixed-point residual before the
#: step, line-search columns.
A_ACT, A_RUN, A_CG, A_RZ, A_COEF, A_M0, A_BACK, A_TOL = 0, 12, 24, 36, 48, 60, 72, 96
#: Counters in ``sc``: columns needing a step, CG columns running, CG iterations, line-search
#: columns left, largest fixed-point residual over the active columns, CG cap, whether the
#: current CG iteration runs.
S_NRUN, S_NCG, S_IT, S_NBACK, S_CHANGE, S_CGMAX, S_LIVE, S_OMEGA = 84, 85, 86, 87, 88, 89, 90, 94
SC_WIDTH = 108
#: Inexact Newton: CG stops a column once its scaled residual is below min(FORCING, m0) m0 (m0
#: its fixed-point residual before the step), and never needs less than a tenth of ``tol``.
FORCING = 0.1
N_PART = 24


@ti.func
def func_block(n, blk):
    """Followers ``lo <= i < hi`` of block ``blk`` (followers are agents 1..n-1)."""
    lo = 1 + blk * BLOCK
    return lo, ti.min(n, lo + BLOCK)


@ti.func
def func_diag(indptr: ti.template(), a0: ti.template(), i):
    """H_ii = deg_i + a_i0 of follower i."""
    return ti.cast(indptr[i] - indptr[i - 1], ti.f64) + a0[i - 1]


@ti.func
def func_neighbour_sums(work: ti.template(), indptr: ti.template(), indices: ti.template(), b, i,
                        base: ti.template()):
    """Sums over follower i's neighbours j of ``work[b, j, base + c]``, c = 0..11 (the column loop
    unrolled: the hot loop of the CG's matrix-vector product)."""
    acc = ti.Vector.zero(ti.f64, 12)
    for e in range(indptr[i - 1], indptr[i]):
        j = indices[e] + 1
        for c in ti.static(range(12)):
            acc[c] += work[b, j, base + c]
    return acc


@ti.func
def func_values(sc: ti.template(), base):
    """The 12 entries ``sc[base + c]`` as a vector (loaded once a block: the arrays may alias,
    so a load inside the agents' loop would be repeated for every agent)."""
    v = ti.Vector.zero(ti.f64, 12)
    for c in ti.static(range(12)):
        v[c] = sc[base + c]
    return v


@ti.func
def func_flags(sc: ti.template(), base):
    """The 12 column flags ``sc[base + c] == 1`` as an int vector."""
    f = ti.Vector([0 for _ in ti.static(range(12))])
    for c in ti.static(range(12)):
        if sc[base + c] == 1.0:
            f[c] = 1
    return f


@ti.func
def func_fixed_point_residual(src: ti.template(), dst: ti.template(), tdst: ti.template(),
                              params: ti.template(), indptr: ti.template(), indices: ti.template(),
                              a0: ti.template(), scal: ti.template(), b, lo, hi, cols):
    """``max_i |T_i(o) - o_i|`` over followers lo..hi-1 per column with ``cols[c] == 1``."""
    h = scal[SCAL.dt]
    res = ti.Vector.zero(ti.f64, 12)
    for i in range(lo, hi):
        acc, deg = func_neighbour_column_sums(dst, indptr, indices, b, i, PHI, dst)
        pin = a0[i - 1]
        d = deg + pin
        for c in range(12):  # run-time column loop: one copy of the update (compile time)
            if cols[c] == 1:
                _w, _g1, _g2, cc, z = func_local_update(src, dst, tdst, params, scal[SCAL.r],
                                                        scal[SCAL.r_sign], b, i, c, acc[c], pin,
                                                        d, h)
                res[c] = ti.max(res[c], ti.abs((z + cc) / d - dst[b, i, PHI + c]))
    return res


@ti.func
def func_block_ssor(work: ti.template(), indptr: ti.template(), indices: ti.template(),
                    a0: ti.template(), sc: ti.template(), b, lo, hi, cols):
    """``work[z] = M^-1 work[r]`` on block lo..hi-1 for the columns ``cols``: the SSOR
    preconditioner of A = H + D restricted to the block, ``M = (Δ + ω L) Δ^-1 (Δ + ω U) /
    (ω (2 - ω))`` (Δ = diag A, L and U its strict lower and upper parts within the block,
    ω = ``sc[S_OMEGA]``), by a forward and a backward substitution. Returns the block's r.z per
    column."""
    omega = sc[S_OMEGA]
    scale = omega * (2.0 - omega)
    for i in range(lo, hi):  # (Δ + ω L) u = ω (2 - ω) r
        acc = ti.Vector.zero(ti.f64, 12)
        for e in range(indptr[i - 1], indptr[i]):
            j = indices[e] + 1
            if j >= lo and j < i:
                for c in ti.static(range(12)):
                    acc[c] += work[b, j, W_Z + c]
        dg = func_diag(indptr, a0, i)
        for c in ti.static(range(12)):
            if cols[c] == 1:
                work[b, i, W_Z + c] = ((scale * work[b, i, W_R + c] + omega * acc[c])
                                       / (dg + work[b, i, W_D + c]))
    rz = ti.Vector.zero(ti.f64, 12)
    for k in range(hi - lo):  # (Δ + ω U) z = Δ u
        i = hi - 1 - k
        acc = ti.Vector.zero(ti.f64, 12)
        for e in range(indptr[i - 1], indptr[i]):
            j = indices[e] + 1
            if j > i and j < hi:
                for c in ti.static(range(12)):
                    acc[c] += work[b, j, W_Z + c]
        dg = func_diag(indptr, a0, i)
        for c in ti.static(range(12)):
            if cols[c] == 1:
                z = work[b, i, W_Z + c] + omega * acc[c] / (dg + work[b, i, W_D + c])
                work[b, i, W_Z + c] = z
                rz[c] += work[b, i, W_R + c] * z
    return rz


@ti.kernel
def kernel_linearise(src: f64_3, dst: f64_3, tdst: f64_2, params: f64_3, indptr: i32_1,
                     indices: i32_1, a0: f64_1, scal: f64_1, work: f64_3, part: f64_2, sc: f64_1,
                     b: ti.i32, go: ti.i32):
    """Linearise at the current values ``dst[b]`` (the active columns): ``work[D]``,
    ``work[r] = rhs - (H + D) o``, ``work[o_old] = o``; per column the fixed-point residual
    ``sc[A_M0 + c]``, whether it needs a Newton step (``sc[A_RUN + c]``: residual above a tenth of
    ``tol``; their count ``sc[S_NRUN]``) and the largest residual ``sc[S_CHANGE]``. With
    ``go = 0`` nothing runs (the engine's compile launch)."""
    n = dst.shape[1]
    n_blocks = go * ((n - 2 + BLOCK) // BLOCK)
    h = scal[SCAL.dt]
    ti.loop_config(block_dim=1)  # one block of followers per task (engine.ensure_taichi)
    for blk in range(n_blocks):
        lo, hi = func_block(n, blk)
        act = func_flags(sc, A_ACT)
        m0 = ti.Vector.zero(ti.f64, 12)
        for i in range(lo, hi):
            acc, deg = func_neighbour_column_sums(dst, indptr, indices, b, i, PHI, dst)
            pin = a0[i - 1]
            d = deg + pin
            for c in range(12):  # run-time column loop (compile time)
                if act[c] == 1:
                    w, g1, g2, cc, zl = func_local_update(src, dst, tdst, params, scal[SCAL.r],
                                                          scal[SCAL.r_sign], b, i, c, acc[c],
                                                          pin, d, h)
                    o = dst[b, i, PHI + c]
                    dd = 0.0
                    res = cc - d * o  # dead row: c_i - (H o)_i
                    if zl != 0.0:  # live row: z^_i - z_i + D_i (w_i - h F(z^_i) - o_i)
                        dd = ti.min(D_MAX, 1.0 / (2.0 * h * g1 * ti.abs(zl)))
                        fz = g1 * zl * ti.abs(zl) + g2 * func_sign(zl)
                        res += zl + dd * (w - h * fz - o)
                    m0[c] = ti.max(m0[c], ti.abs((zl + cc) / d - o))
                    work[b, i, W_O + c] = o
                    work[b, i, W_D + c] = dd
                    work[b, i, W_R + c] = res
        for c in ti.static(range(12)):
            part[blk, c] = m0[c]
    ti.loop_config(serialize=True)
    for _ in range(go):
        tol = scal[SCAL.implicit_tol]
        n_run = 0.0
        change = 0.0
        for c in range(12):
            m = 0.0
            for blk in range(n_blocks):
                m = ti.max(m, part[blk, c])
            run = 0.0
            if sc[A_ACT + c] == 1.0:
                change = ti.max(change, m)
                if m > 0.1 * tol:  # = max |r_i| / (H + D)_ii of the Newton system (its CG test)
                    run = 1.0
            sc[A_M0 + c] = m
            sc[A_RUN + c] = run
            n_run += run
        sc[S_NRUN] = n_run
        sc[S_CHANGE] = change


@ti.kernel
def kernel_cg_start(dst: f64_3, indptr: i32_1, indices: i32_1, a0: f64_1, scal: f64_1,
                    work: f64_3, part: f64_2, sc: f64_1, b: ti.i32, go: ti.i32):
    """Start CG on the columns that need a step (``sc[A_RUN]``): z = M^-1 r and r.z, p = A p = 0
    and beta = 0 (so that the first iteration's p is z); each column's CG tolerance; the line
    search's columns ``sc[A_BACK]`` = those columns; no iteration yet."""
    n = dst.shape[1]
    n_blocks = go * ((n - 2 + BLOCK) // BLOCK)
    ti.loop_config(block_dim=1)
    for blk in range(n_blocks):
        lo, hi = func_block(n, blk)
        run = func_flags(sc, A_RUN)
        rz = func_block_ssor(work, indptr, indices, a0, sc, b, lo, hi, run)
        for i in range(lo, hi):
            for c in ti.static(range(12)):
                work[b, i, W_P + c] = 0.0
                work[b, i, W_AP + c] = 0.0
        for c in ti.static(range(12)):
            part[blk, c] = rz[c]
    ti.loop_config(serialize=True)
    for _ in range(go):
        for c in range(12):
            s = 0.0
            for blk in range(n_blocks):
                s += part[blk, c]
            sc[A_RZ + c] = s
            sc[A_COEF + c] = 0.0
            sc[A_CG + c] = sc[A_RUN + c]
            sc[A_BACK + c] = sc[A_RUN + c]
            m0 = sc[A_M0 + c]  # inexact Newton: CG to a forcing term min(FORCING, m0) of m0
            sc[A_TOL + c] = ti.max(0.1 * scal[SCAL.implicit_tol], ti.min(FORCING, m0) * m0)
        sc[S_NCG] = sc[S_NRUN]
        sc[S_IT] = 0.0


@ti.func
def func_cg_iteration(dst: ti.template(), indptr: ti.template(), indices: ti.template(),
                      a0: ti.template(), work: ti.template(), part: ti.template(),
                      sc: ti.template(), b, go):
    """One CG iteration of the running columns (those of :func:`.observer_solve.func_cg`, step
    for step, but for A p), as two parallel loops over blocks with the scalar steps after each:
    (1) ``p = z + beta p`` and ``A p = A z + beta A p`` (the neighbours' z are final) and the
    blocks' p.A p; (2) ``o += alpha p``, ``r -= alpha A p``, the blocks' largest scaled residual,
    then ``z = M^-1 r`` and r.z within the block. Runs only while a column runs and fewer than
    ``sc[S_CGMAX]`` iterations were taken."""
    n = dst.shape[1]
    n_blocks = (n - 2 + BLOCK) // BLOCK
    ti.loop_config(serialize=True)
    for _ in range(go):
        live = 0.0
        if sc[S_NCG] > 0.0 and sc[S_IT] < sc[S_CGMAX]:
            live = 1.0
        sc[S_LIVE] = live
    ti.loop_config(block_dim=1)
    for blk in range(ti.cast(sc[S_LIVE], ti.i32) * n_blocks * go):  # p, A p and p.A p
        lo, hi = func_block(n, blk)
        run = func_flags(sc, A_CG)
        coef = func_values(sc, A_COEF)
        pap = ti.Vector.zero(ti.f64, 12)
        for i in range(lo, hi):
            acc = func_neighbour_sums(work, indptr, indices, b, i, W_Z)
            d = func_diag(indptr, a0, i)
            for c in ti.static(range(12)):
                if run[c] == 1:
                    beta = coef[c]
                    z = work[b, i, W_Z + c]
                    p = z + beta * work[b, i, W_P + c]
                    ap = (d + work[b, i, W_D + c]) * z - acc[c] + beta * work[b, i, W_AP + c]
                    work[b, i, W_P + c] = p
                    work[b, i, W_AP + c] = ap
                    pap[c] += p * ap
        for c in ti.static(range(12)):
            part[blk, c] = pap[c]
    ti.loop_config(serialize=True)
    for _ in range(ti.cast(sc[S_LIVE], ti.i32) * go):  # alpha = r.z / p.A p
        for c in range(12):
            if sc[A_CG + c] == 1.0:
                pap = 0.0
                for blk in range(n_blocks):
                    pap += part[blk, c]
                if pap > 0.0:
                    sc[A_COEF + c] = sc[A_RZ + c] / pap
                else:
                    sc[A_CG + c] = 0.0
    ti.loop_config(block_dim=1)
    for blk in range(ti.cast(sc[S_LIVE], ti.i32) * n_blocks * go):  # o, r, then z = M^-1 r
        lo, hi = func_block(n, blk)
        run = func_flags(sc, A_CG)
        coef = func_values(sc, A_COEF)
        zmax = ti.Vector.zero(ti.f64, 12)
        for i in range(lo, hi):
            d = func_diag(indptr, a0, i)
            for c in ti.static(range(12)):
                if run[c] == 1:
                    alpha = coef[c]
                    dst[b, i, PHI + c] += alpha * work[b, i, W_P + c]
                    res = work[b, i, W_R + c] - alpha * work[b, i, W_AP + c]
                    work[b, i, W_R + c] = res
                    zmax[c] = ti.max(zmax[c], ti.abs(res / (d + work[b, i, W_D + c])))
        rz = func_block_ssor(work, indptr, indices, a0, sc, b, lo, hi, run)
        for c in ti.static(range(12)):
            part[blk, c] = zmax[c]
            part[blk, 12 + c] = rz[c]
    ti.loop_config(serialize=True)
    for _ in range(ti.cast(sc[S_LIVE], ti.i32) * go):  # stop below tolerance, else beta
        n_cg = 0.0
        for c in range(12):
            if sc[A_CG + c] == 1.0:
                zmax = 0.0
                rz_new = 0.0
                for blk in range(n_blocks):  # in block order: the same sum whatever the threads
                    zmax = ti.max(zmax, part[blk, c])
                    rz_new += part[blk, 12 + c]
                rz = sc[A_RZ + c]
                if zmax <= sc[A_TOL + c] or rz <= 0.0:
                    sc[A_CG + c] = 0.0
                else:
                    sc[A_COEF + c] = rz_new / rz
                    sc[A_RZ + c] = rz_new
                    n_cg += 1.0
        sc[S_NCG] = n_cg
        sc[S_IT] += 1.0


@ti.kernel
def kernel_cg_iterations(dst: f64_3, indptr: i32_1, indices: i32_1, a0: f64_1, work: f64_3,
                         part: f64_2, sc: f64_1, b: ti.i32, go: ti.i32):
    """:data:`CG_PER_LAUNCH` iterations of :func:`func_cg_iteration` (fewer where every column
    stopped: ``sc[S_NCG]``; ``sc[S_IT]`` counts them)."""
    for _k in ti.static(range(CG_PER_LAUNCH)):
        func_cg_iteration(dst, indptr, indices, a0, work, part, sc, b, go)


@ti.kernel
def kernel_damping(src: f64_3, dst: f64_3, tdst: f64_2, params: f64_3, indptr: i32_1,
                   indices: i32_1, a0: f64_1, scal: f64_1, work: f64_3, part: f64_2, sc: f64_1,
                   b: ti.i32, go: ti.i32):
    """One check of the line search on the columns ``sc[A_BACK]``: a column whose fixed-point
    residual at the new values is below ``sc[A_M0]`` leaves it; the others (their count
    ``sc[S_NBACK]``) take half their step, ``o = o_old + (o - o_old) / 2``."""
    n = dst.shape[1]
    n_blocks = go * ((n - 2 + BLOCK) // BLOCK)
    ti.loop_config(block_dim=1)
    for blk in range(n_blocks):
        lo, hi = func_block(n, blk)
        back = func_flags(sc, A_BACK)
        res = func_fixed_point_residual(src, dst, tdst, params, indptr, indices, a0, scal, b,
                                        lo, hi, back)
        for c in ti.static(range(12)):
            part[blk, c] = res[c]
    ti.loop_config(serialize=True)
    for _ in range(go):
        n_back = 0.0
        for c in range(12):
            if sc[A_BACK + c] == 1.0:
                m = 0.0
                for blk in range(n_blocks):
                    m = ti.max(m, part[blk, c])
                if m < sc[A_M0 + c]:
                    sc[A_BACK + c] = 0.0
                else:
                    n_back += 1.0
        sc[S_NBACK] = n_back
    ti.loop_config(block_dim=1)
    for blk in range(ti.select(sc[S_NBACK] > 0.0, 1, 0) * n_blocks):
        lo, hi = func_block(n, blk)
        back = func_flags(sc, A_BACK)
        for i in range(lo, hi):
            for c in ti.static(range(12)):
                if back[c] == 1:
                    old = work[b, i, W_O + c]
                    dst[b, i, PHI + c] = old + 0.5 * (dst[b, i, PHI + c] - old)
