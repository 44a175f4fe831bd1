"""The sampled scheme's fused kernel: parallel over members (in tasks of contiguous members,
:mod:`.member_tasks`), each member's steps serial, one pass of :func:`.sampled.func_pass_sampled`
a step (docs/sampled.md). One kernel instance per set of active features (:mod:`.pipeline`).

Importing this module defines the kernels' builder but compiles nothing and calls no ``ti.init``.
"""

import taichi as ti

from .implicit import func_take_step
from .layout import CTRL, SCAL, STATS, f64_1, f64_2, f64_3, f64_4, i32_1, i64_1
from .member_tasks import func_member_range, func_member_tasks
from .sampled import func_pass_sampled, i64_2
from .stage import pack_of
from .stages import func_record_index

__all__ = ["build_sampled_kernel"]


@ti.func
def func_sampled_steps(state_a: ti.template(), state_b: ti.template(), target_a: ti.template(),
                       target_b: ti.template(), params: ti.template(),
                       leader_offset: ti.template(), indptr: ti.template(),
                       indices: ti.template(), a0: ti.template(), scal: ti.template(),
                       ctrl: ti.template(), stats: ti.template(), rec_target: ti.template(),
                       rec_agents: ti.template(), rec_u: ti.template(), rec_s: ti.template(),
                       rec_terr: ti.template(), rec_lerr: ti.template(), held: ti.template(),
                       ring: ti.template(), ring_sent: ti.template(), last: ti.template(),
                       ge: ti.template(), drop: ti.template(), members: ti.template(),
                       sctrl: ti.template(), sscal: ti.template(), counts: ti.template(),
                       gmask: ti.template(), lstate: ti.template(), fs: ti.template(),
                       fp: ti.template()):
    """The sampled scheme over outer steps ``ctrl[CTRL.k_start] <= k < ctrl[CTRL.k_end]``:
    parallel over members b, serial in time, the buffers swapped as the implicit kernel's. Step
    ``k = n_steps`` is computed for the u it records, and not taken."""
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
                    t = ti.cast(k, ti.f64) * dt
                    for S in ti.static(fs.implicit_step_start):
                        S.implicit_step_start(pack_of(fp, S), state_a, target_a, stats, b, k)
                    et2, el2, umax, bad = func_pass_sampled(
                        state_a, state_b, target_a, target_b, params, leader_offset, indptr,
                        indices, a0, scal, rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr,
                        held, ring, ring_sent, last, ge, drop, members, sctrl, sscal, counts, gmask,
                        lstate, b, dt, j, k, final, t, fs, fp)
                    func_take_step(state_a, state_b, target_a, target_b, stats, b, k, final, tol2,
                                   et2, el2, umax, bad, False)


def build_sampled_kernel(fs, root):
    """The fused sampled kernel of the feature set ``fs`` (root pack type ``root`` or None)."""
    if root is None:
        @ti.kernel
        def kernel_run_fused_sampled(
                state_a: f64_3, state_b: f64_3, target_a: f64_2, target_b: f64_2, params: f64_3,
                leader_offset: f64_2, indptr: i32_1, indices: i32_1, a0: f64_1, scal: f64_1,
                ctrl: i64_1, stats: f64_2, rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4,
                rec_s: f64_4, rec_terr: f64_3, rec_lerr: f64_3, held: f64_3, ring: f64_4,
                ring_sent: f64_3, last: f64_3, ge: f64_2, drop: i64_2, members: i64_1,
                sctrl: i64_1, sscal: f64_1, counts: f64_2, gmask: i64_1, lstate: f64_2):
            func_sampled_steps(state_a, state_b, target_a, target_b, params, leader_offset,
                               indptr, indices, a0, scal, ctrl, stats, rec_target, rec_agents,
                               rec_u, rec_s, rec_terr, rec_lerr, held, ring, ring_sent, last, ge,
                               drop, members, sctrl, sscal, counts, gmask, lstate, fs, scal)
        return kernel_run_fused_sampled

    @ti.kernel
    def kernel_run_fused_sampled_features(
            state_a: f64_3, state_b: f64_3, target_a: f64_2, target_b: f64_2, params: f64_3,
            leader_offset: f64_2, indptr: i32_1, indices: i32_1, a0: f64_1, scal: f64_1,
            ctrl: i64_1, stats: f64_2, rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4,
            rec_s: f64_4, rec_terr: f64_3, rec_lerr: f64_3, held: f64_3, ring: f64_4,
            ring_sent: f64_3, last: f64_3, ge: f64_2, drop: i64_2, members: i64_1,
            sctrl: i64_1, sscal: f64_1, counts: f64_2, gmask: i64_1, lstate: f64_2, fp: root):
        func_sampled_steps(state_a, state_b, target_a, target_b, params, leader_offset, indptr,
                           indices, a0, scal, ctrl, stats, rec_target, rec_agents, rec_u, rec_s,
                           rec_terr, rec_lerr, held, ring, ring_sent, last, ge, drop, members,
                           sctrl, sscal, counts, gmask, lstate, fs, fp)
    return kernel_run_fused_sampled_features
