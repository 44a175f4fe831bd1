"""An aggregation multigrid preconditioner for the agents-parallel Newton-CG (:mod:`.observer_agents`).

The Newton system ``(H + D) o = rhs`` is a graph Laplacian plus a non-negative diagonal; its slow
modes are smooth along the graph between pinned followers (gaps of sqrt(M) on the bench's ring),
which a block SSOR sees only a block at a time. This preconditioner adds coarse levels:

* the hierarchy is built once per topology (:func:`build_hierarchy`, on the host): level l + 1
  aggregates :data:`GROUP` consecutive nodes of level l (follower numbers first), its operator
  the Galerkin product ``P^T A_l P`` of the piecewise-constant aggregation P. For ``A = H + D``
  the off-diagonal part of every level depends on the graph only (minus the number of edges
  between two aggregates), and the diagonal is a constant of the graph plus the restriction of D,
  so only the diagonals are recomputed per Newton step (:func:`kernel_mg_setup`);
* one application (:func:`kernel_mg_apply`) is a V-cycle from zero: on each level a forward
  Gauss-Seidel pass within blocks of :data:`.observer_agents.BLOCK` nodes (the couplings to
  other blocks taken at zero), the residual restricted by sums over the aggregates, down to the
  coarsest level (at most one block, or :data:`LMAX` levels); on the way up the correction
  prolonged by copying and a backward pass within blocks (the couplings to other blocks at the
  values before the pass). The backward pass is the forward one's adjoint, so the V-cycle is a
  symmetric positive definite operator (every level's operator is a diagonally dominant
  M-matrix, on which both passes converge), as CG needs. Every loop runs over blocks or
  aggregates: parallel, and the same bits whatever the number of threads.

Arrays: ``mgv[node, 12 q + c]`` holds per node and column D (q = 0), x (1), b (2) and the values
before the backward pass (3); ``mgc`` the constant diagonal, ``mgp``/``mgi``/``mgw`` the
off-diagonal couplings (CSR, global node numbers, weights > 0), ``lvl[l]`` the first node of
level l (``lvl[l + 1] - lvl[l]`` nodes; 0 for a level the hierarchy does not have).
"""

import numpy as np
import scipy.sparse as sp
import taichi as ti

from .layout import f64_1, f64_2, f64_3, i32_1
from .observer_agents import (A_CG, BLOCK, S_LIVE, W_D, W_R, W_Z, func_block, func_cg_finish,
                             func_cg_iteration, func_flags)

#: Nodes per aggregate.
GROUP = 4
#: Levels at most (the fine one included).
LMAX = 8
M_D, M_X, M_B, M_S = 0, 12, 24, 36
#: ``sc`` entry: the coarse correction's scale (over-correction of unsmoothed aggregation).
S_MGSCALE = 95


def build_hierarchy(indptr: np.ndarray, indices: np.ndarray, a0: np.ndarray) -> dict:
    """The levels of the followers' graph (CSR ``indptr``, ``indices`` over followers 0..M-1,
    pinning ``a0``): ``mgc`` (nodes,), ``mgp`` (nodes + 1,), ``mgi``, ``mgw`` (couplings,),
    ``lvl`` (LMAX + 1,) and ``mgv`` (nodes, 48), zero. Built once per topology."""
    m = len(a0)
    adj = sp.csr_matrix((np.ones(len(indices[:indptr[-1]])), indices[:indptr[-1]], indptr),
                        shape=(m, m))
    a = (sp.diags(np.asarray(adj.sum(axis=1)).ravel() + a0) - adj).tocsr()
    levels = [a]
    while levels[-1].shape[0] > BLOCK and len(levels) < LMAX:
        n = levels[-1].shape[0]
        p = sp.csr_matrix((np.ones(n), np.arange(n) // GROUP, np.arange(n + 1)),
                          shape=(n, (n + GROUP - 1) // GROUP))
        levels.append((p.T @ levels[-1] @ p).tocsr())
    starts = np.cumsum([0] + [lv.shape[0] for lv in levels])
    lvl = np.full(LMAX + 1, starts[-1], dtype=np.int32)
    lvl[:len(starts)] = starts
    diag, ptr, idx, w = [], [np.zeros(1, dtype=np.int64)], [], []
    edges = 0
    for off, lv in zip(starts, levels):
        diag.append(lv.diagonal())
        offd = (sp.diags(lv.diagonal()) - lv).tocsr()  # the couplings, as positive weights
        offd.eliminate_zeros()
        offd.sort_indices()
        ptr.append(offd.indptr[1:].astype(np.int64) + edges)
        edges += offd.nnz
        idx.append(offd.indices + off)
        w.append(offd.data)
    nodes = int(starts[-1])
    return {"mgc": np.concatenate(diag).astype(np.float64),
            "mgp": np.concatenate(ptr).astype(np.int32),
            "mgi": np.concatenate(idx + [np.zeros(1)]).astype(np.int32),
            "mgw": np.concatenate(w + [np.zeros(1)]).astype(np.float64),
            "lvl": lvl, "mgv": np.zeros((nodes, 48))}


@ti.func
def func_range(lvl: ti.template(), l: ti.template()):
    """First node and node count of level l (0 nodes for a level not in the hierarchy)."""
    off = 0
    n = 0
    if ti.static(l < LMAX):
        off = lvl[l]
        n = lvl[l + 1] - lvl[l]
    return off, n


@ti.func
def func_smooth(mgv: ti.template(), mgc: ti.template(), mgp: ti.template(), mgi: ti.template(),
                mgw: ti.template(), lvl: ti.template(), sc: ti.template(), l: ti.template(),
                forward: ti.template(), go):
    """The forward (from x = 0, other blocks at 0) or backward (other blocks at ``M_S``) pass of
    Gauss-Seidel within each block of level l."""
    off, n = func_range(lvl, l)
    ti.loop_config(block_dim=1)
    for blk in range(go * ((n + BLOCK - 1) // BLOCK)):
        lo = off + blk * BLOCK
        hi = ti.min(off + n, lo + BLOCK)
        run = func_flags(sc, A_CG)
        for k in range(hi - lo):
            i = lo + k
            if ti.static(not forward):
                i = hi - 1 - k
            acc = ti.Vector.zero(ti.f64, 12)
            for e in range(mgp[i], mgp[i + 1]):
                j = mgi[e]
                we = mgw[e]
                if ti.static(forward):
                    if j >= lo and j < i:
                        for c in ti.static(range(12)):
                            acc[c] += we * mgv[j, M_X + c]
                else:
                    inside = j >= lo and j < hi
                    for c in ti.static(range(12)):
                        acc[c] += we * ti.select(inside, mgv[j, M_X + c], mgv[j, M_S + c])
            for c in ti.static(range(12)):
                if run[c] == 1:
                    mgv[i, M_X + c] = (mgv[i, M_B + c] + acc[c]) / (mgc[i] + mgv[i, M_D + c])


@ti.func
def func_restrict(mgv: ti.template(), mgc: ti.template(), mgp: ti.template(), mgi: ti.template(),
                  mgw: ti.template(), lvl: ti.template(), sc: ti.template(), l: ti.template(), go):
    """b of level l + 1: per aggregate, the sum of level l's residuals b - A x."""
    off, n = func_range(lvl, l)
    offc, nc = func_range(lvl, l + 1)
    ti.loop_config(block_dim=1)
    for blk in range(go * ((nc + BLOCK - 1) // BLOCK)):
        run = func_flags(sc, A_CG)
        for big in range(offc + blk * BLOCK, ti.min(offc + nc, offc + (blk + 1) * BLOCK)):
            acc = ti.Vector.zero(ti.f64, 12)
            first = off + (big - offc) * GROUP
            for i in range(first, ti.min(off + n, first + GROUP)):
                for c in ti.static(range(12)):
                    acc[c] += mgv[i, M_B + c] - (mgc[i] + mgv[i, M_D + c]) * mgv[i, M_X + c]
                for e in range(mgp[i], mgp[i + 1]):
                    j = mgi[e]
                    for c in ti.static(range(12)):
                        acc[c] += mgw[e] * mgv[j, M_X + c]
            for c in ti.static(range(12)):
                if run[c] == 1:
                    mgv[big, M_B + c] = acc[c]


@ti.func
def func_prolong(mgv: ti.template(), lvl: ti.template(), sc: ti.template(), l: ti.template(), go):
    """x of level l += ``sc[S_MGSCALE]`` times the correction of its aggregate (level l + 1,
    where there is one); then the values before the backward pass."""
    scale = sc[S_MGSCALE]
    off, n = func_range(lvl, l)
    offc, nc = func_range(lvl, l + 1)
    ti.loop_config(block_dim=1)
    for blk in range(go * ((n + BLOCK - 1) // BLOCK)):
        for i in range(off + blk * BLOCK, ti.min(off + n, off + (blk + 1) * BLOCK)):
            for c in ti.static(range(12)):
                x = mgv[i, M_X + c]
                if nc > 0:
                    x += scale * mgv[offc + (i - off) // GROUP, M_X + c]
                mgv[i, M_X + c] = x
                mgv[i, M_S + c] = x


@ti.kernel
def kernel_mg_setup(work: f64_3, mgv: f64_2, lvl: i32_1, b: ti.i32, go: ti.i32):
    """The diagonals' Newton part per level: D of the fine level from ``work[b, :, W_D]``, each
    coarser level's the sums over its aggregates."""
    for l in ti.static(range(LMAX)):
        off, n = func_range(lvl, l)
        offf, nf = func_range(lvl, ti.static(max(l - 1, 0)))
        ti.loop_config(block_dim=1)
        for blk in range(go * ((n + BLOCK - 1) // BLOCK)):
            for i in range(off + blk * BLOCK, ti.min(off + n, off + (blk + 1) * BLOCK)):
                for c in ti.static(range(12)):
                    if ti.static(l == 0):
                        mgv[i, M_D + c] = work[b, i + 1, W_D + c]
                    else:
                        s = 0.0
                        first = offf + (i - off) * GROUP
                        for k in range(first, ti.min(offf + nf, first + GROUP)):
                            s += mgv[k, M_D + c]
                        mgv[i, M_D + c] = s


@ti.kernel
def kernel_mg_apply(dst: f64_3, work: f64_3, part: f64_2, sc: f64_1, mgv: f64_2, mgc: f64_1,
                    mgp: i32_1, mgi: i32_1, mgw: f64_1, lvl: i32_1, b: ti.i32, go: ti.i32):
    """``work[z] = B work[r]`` (one V-cycle) for the columns ``sc[A_CG]`` while ``sc[S_LIVE]``;
    the followers' blocks' r.z into ``part[blk, 12 + c]``."""
    n = dst.shape[1]
    live = go * ti.cast(sc[S_LIVE], ti.i32)
    ti.loop_config(block_dim=1)
    for blk in range(live * ((n - 2 + BLOCK) // BLOCK)):
        lo, hi = func_block(n, blk)
        for i in range(lo, hi):
            for c in ti.static(range(12)):
                mgv[i - 1, M_B + c] = work[b, i, W_R + c]
    for l in ti.static(range(LMAX)):
        func_smooth(mgv, mgc, mgp, mgi, mgw, lvl, sc, l, True, live)
        func_restrict(mgv, mgc, mgp, mgi, mgw, lvl, sc, l, live)
    for k in ti.static(range(LMAX)):
        func_prolong(mgv, lvl, sc, LMAX - 1 - k, live)
        func_smooth(mgv, mgc, mgp, mgi, mgw, lvl, sc, LMAX - 1 - k, False, live)
    ti.loop_config(block_dim=1)
    for blk in range(live * ((n - 2 + BLOCK) // BLOCK)):
        lo, hi = func_block(n, blk)
        run = func_flags(sc, A_CG)
        rz = ti.Vector.zero(ti.f64, 12)
        for i in range(lo, hi):
            for c in ti.static(range(12)):
                if run[c] == 1:
                    z = mgv[i - 1, M_X + c]
                    work[b, i, W_Z + c] = z
                    rz[c] += work[b, i, W_R + c] * z
        for c in ti.static(range(12)):
            part[blk, 12 + c] = rz[c]


@ti.kernel
def kernel_cg_half(dst: f64_3, indptr: i32_1, indices: i32_1, a0: f64_1, work: f64_3,
                   part: f64_2, sc: f64_1, b: ti.i32, go: ti.i32):
    """A CG iteration up to its preconditioner (:func:`.observer_agents.func_cg_iteration`);
    :func:`kernel_mg_apply`, then :func:`kernel_cg_finish`, complete it."""
    func_cg_iteration(dst, indptr, indices, a0, work, part, sc, b, go, True)


@ti.kernel
def kernel_cg_finish(dst: f64_3, part: f64_2, sc: f64_1, go: ti.i32):
    """The scalar step closing a CG iteration (:func:`.observer_agents.func_cg_finish`)."""
    func_cg_finish(dst, part, sc, go)
