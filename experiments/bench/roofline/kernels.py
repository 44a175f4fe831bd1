"""Roofline kernels of issue 18: what this CPU allows one explicit step at 10^5-10^6 followers.

* :func:`k_stream_rows`, :func:`k_stream_soa`: read and write exactly a step's state bytes, 20
  numbers per agent in and 20 out, in the engine's rows ``(N, 20)`` and in struct-of-arrays form
  ``(20, N)``, one multiply-add per number, parallel over blocks of 512 agents with one block per
  task (as the engine's per-step kernel, ``PER_STEP_BLOCK``, ``ti.loop_config(block_dim=1)``).
* :func:`k_step_layout`: the engine's own per-step body
  (:func:`ti_encircle.backends.taichi.explicit.func_step_blocks`, the plain instance) on the
  state in rows (as the engine) or, through :class:`SoA`, in struct-of-arrays form: the same
  arithmetic in the same order, only the addresses change (the results are compared bit for bit).
* :func:`k_observer_stage`: the step's most expensive stage alone, the neighbour sums and the
  observer update (9), (16) of every follower (12 columns read from the neighbours, 12 written),
  in either layout.
* :func:`k_compute_cached`: the engine's per-agent code (:func:`~.explicit.func_agent`, plain)
  for every agent of a large swarm, but on a small state that stays in cache (agent i works on
  slot ``i mod 31`` of one of 16 small copies): the step's arithmetic without its memory
  traffic.

Importing compiles nothing.
"""

import taichi as ti
from taichi.lang import impl

from ti_encircle.backends.taichi.explicit import func_agent, func_step_blocks
from ti_encircle.backends.taichi.layout import (SCAL, STATS, f64_1, f64_2, f64_3, f64_4, i32_1,
                                                i64_1, state_2, state_3)
from ti_encircle.backends.taichi.stages import (
    func_observer_drift, func_observer_residuals, func_observer_stiffness, func_sign,
)
from ti_encircle.problem.build import BETA, PHI

BLOCK = 512  # agents per parallel task, as PER_STEP_BLOCK
any_2 = ti.types.ndarray(ndim=2)


class SoA:
    """A (B, 20, N) struct-of-arrays ndarray seen as the (B, N, 20) rows the stages index:
    ``SoA(x)[b, i, c]`` is ``x[b, c, i]``. Created inside a kernel; copies nothing (the pattern
    of ``ti_encircle.backends.taichi.double_buffer.Half``)."""

    _is_taichi_function = False

    def __init__(self, arr):
        self.arr = arr

    @property
    def shape(self):
        s = self.arr.shape
        return (s[0], s[2], s[1])

    def __getitem__(self, key):
        b, i, c = key
        return impl.subscript(None, self.arr, b, c, i)


@ti.kernel
def k_stream_rows(src: any_2, dst: any_2, a: ti.f64):
    """dst[i, c] = a src[i, c] + 1 for the (N, 20) rows, one block of agents per task."""
    n = src.shape[0]
    ti.loop_config(block_dim=1)
    for blk in range((n + BLOCK - 1) // BLOCK):
        for i in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):
            for c in ti.static(range(20)):
                dst[i, c] = a * src[i, c] + 1.0


@ti.kernel
def k_stream_rows_params(src: any_2, dst: any_2, params: any_2, a: ti.f64):
    """:func:`k_stream_rows` that also reads each agent's 18 float64 coefficients (``params``
    (N, 18), which the engine's step reads for every agent): 464 bytes per agent."""
    n = src.shape[0]
    ti.loop_config(block_dim=1)
    for blk in range((n + BLOCK - 1) // BLOCK):
        for i in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):
            p = 0.0
            for c in ti.static(range(18)):
                p += params[i, c]
            for c in ti.static(range(20)):
                dst[i, c] = a * src[i, c] + p


@ti.kernel
def k_stream_soa(src: any_2, dst: any_2, a: ti.f64):
    """The same for (20, N) struct-of-arrays."""
    n = src.shape[1]
    ti.loop_config(block_dim=1)
    for blk in range((n + BLOCK - 1) // BLOCK):
        for c in ti.static(range(20)):
            for i in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):
                dst[c, i] = a * src[c, i] + 1.0


@ti.kernel
def k_step_layout(src: state_3, dst: state_3, tsrc: state_2, tdst: state_2,
                  params: f64_3, leader_offset: f64_2, indptr: i32_1, indices: i32_1, a0: f64_1,
                  scal: f64_1, ctrl: i64_1, stats: f64_2,
                  rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4,
                  rec_terr: f64_3, rec_lerr: f64_3, man: f64_1, rec_comp: f64_4,
                  soa: ti.template()):
    """``step_plain.kernel_step_plain`` with the state in rows (``soa`` False: the engine's
    kernel, argument for argument) or in (B, 20, N) struct-of-arrays form."""
    if ti.static(soa):
        func_step_blocks(SoA(src), SoA(dst), tsrc, tdst, params, leader_offset, indptr, indices,
                         a0, scal, ctrl, stats, rec_target, rec_agents, rec_u, rec_s, rec_terr,
                         rec_lerr, man, man, man, man, man, 0, rec_comp, False)
    else:
        func_step_blocks(src, dst, tsrc, tdst, params, leader_offset, indptr, indices, a0, scal,
                         ctrl, stats, rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr,
                         man, man, man, man, man, 0, rec_comp, False)


@ti.func
def func_observer_stage(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                        params: ti.template(), indptr: ti.template(), indices: ti.template(),
                        a0: ti.template(), scal: ti.template(), h, b, i):
    """The observer update of (9), (16) of follower i, as in ``explicit.func_advance_agent``."""
    z = func_observer_residuals(src, tsrc, indptr, indices, a0, b, i)
    rho = func_observer_stiffness(params, b, i, z)
    r = scal[SCAL.r]
    for obs in ti.static(range(2)):
        for lvl in ti.static(range(3)):
            g_sig = params[b, i, 6 * obs + lvl]
            g_sgn = params[b, i, 6 * obs + BETA + lvl]
            for c in ti.static(range(2)):
                col = 6 * obs + 2 * lvl + c
                zc = z[col]
                drift = func_observer_drift(src, r, scal[SCAL.r_sign], b, i, col)
                dst[b, i, PHI + col] = src[b, i, PHI + col] + h * (drift - g_sig * zc * ti.abs(zc) - g_sgn * func_sign(zc))
    return rho


@ti.kernel
def k_observer_stage(src: state_3, dst: state_3, tsrc: state_2, params: f64_3, indptr: i32_1,
                     indices: i32_1, a0: f64_1, scal: f64_1, stats: f64_2, h: ti.f64,
                     soa: ti.template()):
    """:func:`func_observer_stage` for every follower of member 0, rows or struct-of-arrays."""
    n = src.shape[1]
    if ti.static(soa):
        n = src.shape[2]
    ti.loop_config(block_dim=1)
    for blk in range((n + BLOCK - 1) // BLOCK):
        rho = 0.0
        for i in range(ti.max(1, blk * BLOCK), ti.min(n, (blk + 1) * BLOCK)):
            if ti.static(soa):
                rho = ti.max(rho, func_observer_stage(SoA(src), SoA(dst), tsrc, params, indptr,
                                                      indices, a0, scal, h, 0, i))
            else:
                rho = ti.max(rho, func_observer_stage(src, dst, tsrc, params, indptr, indices,
                                                      a0, scal, h, 0, i))
        ti.atomic_max(stats[0, STATS.rho], rho)


@ti.kernel
def k_compute_cached(n: ti.i32, src: state_3, dst: state_3, tsrc: state_2, tdst: state_2,
                     params: f64_3, leader_offset: f64_2, indptr: i32_1, indices: i32_1,
                     a0: f64_1, scal: f64_1, stats: f64_2,
                     rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4,
                     rec_terr: f64_3, rec_lerr: f64_3, man: f64_1, rec_comp: f64_4, h: ti.f64):
    """``func_agent`` (plain, first sub-step, nothing recorded) for n agent-steps, agent q of
    block blk on follower ``1 + q mod (n_small - 1)`` of small member ``blk mod B``: the state
    read and written stays in cache, so this is the arithmetic of a step without its traffic."""
    n_small = src.shape[1]
    n_mem = src.shape[0]
    ti.loop_config(block_dim=1)
    for blk in range((n + BLOCK - 1) // BLOCK):
        b = blk % n_mem
        rho = 0.0
        et2 = 0.0
        umax = 0.0
        bad = 0
        for q in range(blk * BLOCK, ti.min(n, (blk + 1) * BLOCK)):
            i = 1 + q % (n_small - 1)
            r_i, et_i, el_i, u_i, bad_i = func_agent(
                src, dst, tsrc, tdst, params, leader_offset, indptr, indices, a0, scal,
                rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr, b, i, h, 1, -1, man, man,
                0.0, man, man, man, 0, rec_comp, False)
            rho = ti.max(rho, r_i)
            et2 = ti.max(et2, ti.max(et_i, el_i))
            umax = ti.max(umax, u_i)
            bad = bad | bad_i
        ti.atomic_max(stats[b, STATS.rho], rho)
        ti.atomic_max(stats[b, STATS.max_et2], et2)
        ti.atomic_max(stats[b, STATS.peak_u], umax)
        ti.atomic_max(stats[b, STATS.bad], ti.cast(bad, ti.f64))
