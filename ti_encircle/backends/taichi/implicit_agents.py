"""The implicit scheme parallel over agents: one member's step as kernels over blocks of followers.

The member-parallel kernel (:mod:`.implicit`) runs each ensemble member's time loop in one thread,
so one large swarm used one core. :class:`AgentsImplicit` runs the same step (target (2), the
leader's implicit sliding mode, the observers (9), (16) by the Newton-CG solve of
:mod:`.observer_agents`, the followers' sliding modes (20)-(21)) as a short sequence of kernels
whose outermost loops run over blocks of followers, driven from the host: per step a head kernel
(target and leader, serial), a warm-start kernel, the solve's kernels and a tail kernel (followers,
statistics, buffer swap). Members run one after the other, each over all cores, so an ensemble
member equals its single run. :func:`uses_agents` decides which of the two a run takes: a swarm of
at least :data:`AGENTS_MIN_FOLLOWERS` followers solved by Newton-CG, without features (their hooks
are in the member-parallel kernel only).

The solve differs from the member-parallel one in order, not in what it solves: no Gauss-Seidel
sweeps before or between the Newton steps (a step starts with the Newton step at the warm start),
a block preconditioner in place of the global SSOR, and the convergence test of
:func:`.observer_agents.kernel_linearise` (the fixed-point residual ``max |T(o) - o| <= tol``, at
the values kept). ``sweeps`` in the solver's statistics count those evaluations of T.
"""

import numpy as np
import taichi as ti

from ...problem.build import BETA, COS, NEWTON_MAX, PHI, PSI, SIN, STATE_WIDTH
from .implicit import func_implicit_smc
from .layout import CTRL, FAIL_NONFINITE, OVERFLOW, SCAL, STATS, f64_1, f64_2, f64_3, f64_4, i64_1
from .observer_agents import (A_ACT, BLOCK, N_PART, S_CGMAX, S_CHANGE, S_IT, S_NBACK, S_NCG,
                              S_OMEGA, SC_WIDTH, func_block, kernel_cg_iterations, kernel_cg_start,
                              kernel_damping, kernel_linearise)
from .observer_solve import MAX_HALVINGS
from .pipeline import feature_set
from .stages import (func_follower_errors, func_leader_errors, func_observer_drift,
                     func_observer_errors, func_record_index, func_reference_state,
                     func_target_dynamics)

#: Followers from which a run without features solved by Newton-CG takes :class:`AgentsImplicit`.
AGENTS_MIN_FOLLOWERS = 3000
#: ``sc`` entries of the step: the head's sum of the new state and largest |u|, whether the step
#: is taken.
H_TOTAL, H_UMAX, H_TAKE = 91, 92, 93
#: The kernels' (empty) feature set: the features' hooks are the member-parallel kernel's.
PLAIN = feature_set((), "fused_loop")
#: Relaxation of the block SSOR preconditioner (:func:`.observer_agents.func_block_ssor`).
SSOR_OMEGA = 1.8


def uses_agents(buf) -> bool:
    """Whether a run's buffers (``RunBuffers`` of the implicit scheme) take the agents-parallel
    step: Newton-CG work arrays, no feature stages, at least :data:`AGENTS_MIN_FOLLOWERS`
    followers."""
    return (buf.key == () and buf.work.shape[1] > 1
            and buf.state_a.shape[1] - 1 >= AGENTS_MIN_FOLLOWERS)


@ti.kernel
def kernel_head(src: f64_3, dst: f64_3, tsrc: f64_2, tdst: f64_2, params: f64_3,
                leader_offset: f64_2, scal: f64_1, ctrl: i64_1, rec_target: f64_3,
                rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4, sc: f64_1, b: ti.i32,
                k: ti.i32, go: ti.i32):
    """Step k of member b, serial part: records of the target and the leader at step k, the
    target (2), the leader's errors (18) and implicit sliding mode (func_implicit_smc)."""
    ti.loop_config(serialize=True)
    for _ in range(go):
        h = scal[SCAL.dt]
        j = func_record_index(k, ctrl[CTRL.n_steps], ctrl[CTRL.rec_interval])
        if j >= 0:
            for c in ti.static(range(6)):
                rec_target[b, j, c] = tsrc[b, c]
                rec_agents[b, j, 0, c] = src[b, 0, c]
        total = func_target_dynamics(tsrc, tdst, scal[SCAL.r], b, h)
        e = func_leader_errors(src, tsrc, leader_offset, b)
        off0 = ti.Vector([tdst[b, 4], tdst[b, 5]])
        ff = ti.Vector.zero(ti.f64, 2)
        u, s, tot = func_implicit_smc(src, dst, params, scal, b, 0, e, off0, h, False, ff,
                                      ti.cast(k, ti.f64) * h, PLAIN, scal)
        total += tot
        if j >= 0:
            for c in ti.static(range(2)):
                rec_u[b, j, 0, c] = u[c]
                rec_s[b, j, 0, c] = s[c]
        sc[H_TOTAL] = total
        sc[H_UMAX] = ti.max(ti.abs(u[0]), ti.abs(u[1]))



@ti.kernel
def kernel_warm(src: f64_3, dst: f64_3, tdst: f64_2, params: f64_3, scal: f64_1, ctrl: i64_1,
                rec_agents: f64_4, part: f64_2, sc: f64_1, b: ti.i32, k: ti.i32, go: ti.i32):
    """Step k of member b: the followers' records at step k and the observers' warm start (the
    predictor plus what the implicit terms did in the previous step, as :mod:`.implicit`); a
    column whose consensus ``o = ref+`` satisfies every follower's inclusion takes it and is not
    solved (``sc[A_ACT + c] = 0``)."""
    n = dst.shape[1]
    n_blocks = go * ((n - 2 + BLOCK) // BLOCK)
    h = scal[SCAL.dt]
    r = scal[SCAL.r]
    r_sign = scal[SCAL.r_sign]
    j = func_record_index(k, ctrl[CTRL.n_steps], ctrl[CTRL.rec_interval])
    ti.loop_config(block_dim=1)
    for blk in range(n_blocks):
        lo, hi = func_block(n, blk)
        fails = ti.Vector.zero(ti.f64, 12)
        for i in range(lo, hi):
            if j >= 0:
                for c in ti.static(range(6)):
                    rec_agents[b, j, i, c] = src[b, i, c]
            for c in range(12):  # column order: each drift reads columns not yet overwritten
                w = src[b, i, PHI + c] + h * func_observer_drift(src, r, r_sign, b, i, c)
                warm = w
                if k > 0:
                    warm += (src[b, i, PHI + c] - dst[b, i, PHI + c]) - h * func_observer_drift(dst, r, r_sign, b, i, c)
                dst[b, i, PHI + c] = warm
                g2 = params[b, i, 6 * (c // 6) + BETA + (c % 6) // 2]
                if ti.abs(func_reference_state(tdst, dst, b, c) - w) > h * g2:
                    fails[c] = 1.0
        for c in ti.static(range(12)):
            part[blk, c] = fails[c]
    ti.loop_config(serialize=True)
    for _ in range(go):
        for c in range(12):
            f = 0.0
            for blk in range(n_blocks):
                f = ti.max(f, part[blk, c])
            sc[A_ACT + c] = f
    ti.loop_config(block_dim=1)
    for blk in range(n_blocks):
        lo, hi = func_block(n, blk)
        for i in range(lo, hi):
            for c in range(12):
                if sc[A_ACT + c] == 0.0:
                    dst[b, i, PHI + c] = func_reference_state(tdst, dst, b, c)


@ti.kernel
def kernel_tail(src: f64_3, dst: f64_3, tsrc: f64_2, tdst: f64_2, params: f64_3, scal: f64_1,
                ctrl: i64_1, stats: f64_2, rec_u: f64_4, rec_s: f64_4, rec_terr: f64_3,
                rec_lerr: f64_3, part: f64_2, sc: f64_1, b: ti.i32, k: ti.i32, go: ti.i32):
    """Step k of member b, after the solve: the followers' errors (19) and implicit sliding modes
    against the new observers, their records, the step's statistics (as
    :func:`.implicit.func_implicit_steps`), and, where the step is taken, the buffers swapped."""
    n = dst.shape[1]
    n_blocks = go * ((n - 2 + BLOCK) // BLOCK)
    h = scal[SCAL.dt]
    t = ti.cast(k, ti.f64) * h
    j = func_record_index(k, ctrl[CTRL.n_steps], ctrl[CTRL.rec_interval])
    ti.loop_config(block_dim=1)
    for blk in range(n_blocks):
        lo, hi = func_block(n, blk)
        total = 0.0
        umax = 0.0
        et2 = 0.0
        el2 = 0.0
        for i in range(lo, hi):
            e_i = func_follower_errors(src, params, b, i)
            co = params[b, i, COS]
            si = params[b, i, SIN]
            off = ti.Vector.zero(ti.f64, 2)  # phi_a+ + R (a_hat+ - phi_a+)
            dx = dst[b, i, PSI + 4] - dst[b, i, PHI + 4]
            dy = dst[b, i, PSI + 5] - dst[b, i, PHI + 5]
            off[0] = dst[b, i, PHI + 4] + (co * dx - si * dy)
            off[1] = dst[b, i, PHI + 5] + (si * dx + co * dy)
            ff_i = ti.Vector.zero(ti.f64, 2)
            u_i, s_i, tot_i = func_implicit_smc(src, dst, params, scal, b, i, e_i, off, h, False,
                                                ff_i, t, PLAIN, scal)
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
        part[blk, 0] = total
        part[blk, 1] = umax
        part[blk, 2] = et2
        part[blk, 3] = el2
    ti.loop_config(serialize=True)
    for _ in range(go):
        total = sc[H_TOTAL]
        umax = sc[H_UMAX]
        et2 = 0.0
        el2 = 0.0
        for blk in range(n_blocks):  # in block order: the same sums whatever the threads
            total += part[blk, 0]
            umax = ti.max(umax, part[blk, 1])
            et2 = ti.max(et2, part[blk, 2])
            el2 = ti.max(el2, part[blk, 3])
        tol2 = scal[SCAL.tol] * scal[SCAL.tol]
        stats[b, STATS.peak_u] = ti.max(stats[b, STATS.peak_u], umax)
        if et2 > tol2:
            stats[b, STATS.last_t] = ti.cast(k, ti.f64)
        if el2 > tol2:
            stats[b, STATS.last_l] = ti.cast(k, ti.f64)
        take = 0.0
        if k == ctrl[CTRL.n_steps]:
            pass  # computed for the u it records, not taken
        elif not ti.abs(total) <= OVERFLOW:
            stats[b, STATS.fail] = FAIL_NONFINITE
            stats[b, STATS.fail_step] = ti.cast(k, ti.f64)
        else:
            stats[b, STATS.sub_total] += 1.0
            stats[b, STATS.sub_max] = 1.0
            take = 1.0
            for c in ti.static(range(6)):
                tmp = tsrc[b, c]
                tsrc[b, c] = tdst[b, c]
                tdst[b, c] = tmp
        sc[H_TAKE] = take
    ti.loop_config(block_dim=1)
    for blk in range(ti.cast(sc[H_TAKE], ti.i32) * ((n + BLOCK - 1) // BLOCK) * go):
        for i in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):  # swap, so that dst keeps
            for c in ti.static(range(STATE_WIDTH)):                # step k for the warm start
                tmp = src[b, i, c]
                src[b, i, c] = dst[b, i, c]
                dst[b, i, c] = tmp


class AgentsImplicit:
    """The implicit scheme's steps parallel over agents, called as the member kernel is
    (``kernel(*args)`` with the window ``ctrl[k_start:k_end]``; the arguments are ignored:
    it works on the run's buffers ``buf``). A call with an empty window launches every kernel
    once doing nothing (the engine's compile launch)."""

    def __init__(self, buf):
        self.buf = buf
        n_blocks = max(1, (buf.state_a.shape[1] - 2 + BLOCK) // BLOCK)
        self.part = np.zeros((n_blocks, N_PART))
        self.sc = np.zeros(SC_WIDTH)
        self.sc[S_CGMAX] = float(buf.ctrl[CTRL.cg_max])
        self.sc[S_OMEGA] = SSOR_OMEGA

    def __call__(self, *_args) -> None:
        buf = self.buf
        k0, k1 = int(buf.ctrl[CTRL.k_start]), int(buf.ctrl[CTRL.k_end])
        if k0 == k1:
            for b in range(buf.stats.shape[0]):
                self._step(b, 0, go=0)
            return
        for b in range(buf.stats.shape[0]):
            for k in range(k0, k1):
                if buf.stats[b, STATS.fail] != 0.0:
                    break
                self._step(b, k)

    def _step(self, b: int, k: int, go: int = 1) -> None:
        """Step k of member b (state in ``state_a``, computed into ``state_b``, then swapped)."""
        buf, sc, part = self.buf, self.sc, self.part
        src, dst, tsrc, tdst = buf.state_a, buf.state_b, buf.target_a, buf.target_b
        solve = (src, dst, tdst, buf.params, buf.indptr, buf.indices, buf.a0, buf.scal, buf.work,
                 part, sc, b, go)
        cg = (dst, buf.indptr, buf.indices, buf.a0, buf.work, part, sc, b, go)
        kernel_head(src, dst, tsrc, tdst, buf.params, buf.leader_offset, buf.scal, buf.ctrl,
                       buf.rec_target, buf.rec_agents, buf.rec_u, buf.rec_s, sc, b, k, go)
        kernel_warm(src, dst, tdst, buf.params, buf.scal, buf.ctrl, buf.rec_agents, part, sc, b,
                    k, go)
        tol = buf.scal[SCAL.implicit_tol]
        max_sweeps = int(buf.ctrl[CTRL.max_sweeps])
        sweeps = newton = iterations = 0
        change = 0.0
        if go == 0 or sc[A_ACT:A_ACT + 12].any():
            while True:
                kernel_linearise(*solve)  # T at the current values: residual, Newton system
                sweeps += 1
                change = float(sc[S_CHANGE])
                if go == 0 or change <= tol or newton >= NEWTON_MAX or sweeps >= max_sweeps:
                    break
                kernel_cg_start(dst, buf.indptr, buf.indices, buf.a0, buf.scal, buf.work, part, sc, b, go)
                while sc[S_NCG] > 0.0 and sc[S_IT] < sc[S_CGMAX]:
                    kernel_cg_iterations(*cg)
                iterations += int(sc[S_IT])
                newton += 1
                for _ in range(MAX_HALVINGS):  # the line search on the fixed-point residual
                    kernel_damping(*solve)
                    if sc[S_NBACK] == 0.0:
                        break
        if go == 0:
            kernel_cg_start(dst, buf.indptr, buf.indices, buf.a0, buf.scal, buf.work, part, sc, b, go)
            kernel_cg_iterations(*cg)
            kernel_damping(*solve)
        elif k < int(buf.ctrl[CTRL.n_steps]):
            st = buf.stats[b]
            st[STATS.sweeps_total] += sweeps
            st[STATS.sweeps_max] = max(st[STATS.sweeps_max], sweeps)
            st[STATS.newton_total] += newton
            st[STATS.cg_total] += iterations
            st[STATS.cg_max] = max(st[STATS.cg_max], iterations)
            if not change <= tol:
                st[STATS.unconverged] += 1.0
                st[STATS.unconverged_max] = max(st[STATS.unconverged_max], change)
        kernel_tail(src, dst, tsrc, tdst, buf.params, buf.scal, buf.ctrl, buf.stats, buf.rec_u,
                    buf.rec_s, buf.rec_terr, buf.rec_lerr, part, sc, b, k, go)
