"""The per-step launch of the sampled scheme (docs/sampled.md): one outer step in three
parallel launches, so that one large swarm uses every core.

The pieces are those of the fused kernel (:mod:`.sampled`), run in parallel where they are
independent: the target and the leader (one task per member: :func:`.sampled.func_leader_step`);
every agent's message (one task per (member, agent): :func:`.sampled.func_send`); every
follower's arrivals, observer solve and sliding mode (one task per (member, follower):
:func:`.sampled_links.func_arrive`, :func:`.sampled.func_follower_step`, which read only
``src``, the ring and the follower's own links, and write only its own row and links). The
maxima of a step are merged by atomic max and the counts by atomic adds of 1.0 (exact, so
order-independent): a run equals the fused launch's to rounding and its counts exactly. The
host swaps ``src`` and ``dst`` between steps
(:meth:`ti_encircle.backends.taichi.schemes.SampledScheme.run_per_step`).
"""

import taichi as ti

from .layout import CTRL, OVERFLOW, SCAL, STATS, f64_1, f64_2, f64_3, f64_4, i32_1, i64_1
from .sampled import func_follower_step, func_init_agent, func_leader_step, func_send, i64_2
from .sampled_links import func_arrive, func_init_links
from .stages import func_record_index

__all__ = ["build_sampled_step_kernels"]


def build_sampled_step_kernels(fs, root):
    """The three kernels (leader, send, followers) of one per-step sampled step for the feature
    set ``fs`` (root pack type ``root``; None: the kernels take the core ``scal`` in its place,
    as the plain kernels of :mod:`.pipeline`)."""
    pack = root if root is not None else f64_1

    @ti.kernel
    def kernel_sampled_leader(src: f64_3, dst: f64_3, tsrc: f64_2, tdst: f64_2, params: f64_3,
                              leader_offset: f64_2, scal: f64_1, ctrl: i64_1, stats: f64_2,
                              rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4,
                              rec_s: f64_4, fp: pack):
        k = ti.cast(ctrl[CTRL.k_start], ti.i32)
        j = func_record_index(k, ctrl[CTRL.n_steps], ctrl[CTRL.rec_interval])
        t = ti.cast(k, ti.f64) * scal[SCAL.dt]
        for b in range(src.shape[0]):
            umax, total = func_leader_step(src, dst, tsrc, tdst, params, leader_offset, scal,
                                           rec_target, rec_agents, rec_u, rec_s, b,
                                           scal[SCAL.dt], j, t, fs, fp)
            ti.atomic_max(stats[b, STATS.peak_u], umax)
            if not ti.abs(total) <= OVERFLOW:
                stats[b, STATS.bad] = 1.0

    @ti.kernel
    def kernel_sampled_send(src: f64_3, dst: f64_3, tsrc: f64_2, tdst: f64_2, scal: f64_1,
                            ctrl: i64_1, ring: f64_4, ring_sent: f64_3, last: f64_3,
                            drop: i64_2, sctrl: i64_1, sscal: f64_1, counts: f64_2):
        k = ti.cast(ctrl[CTRL.k_start], ti.i32)
        count = ti.select(k < ctrl[CTRL.n_steps], 1, 0)
        t = ti.cast(k, ti.f64) * scal[SCAL.dt]
        for b, i in ti.ndrange(src.shape[0], src.shape[1]):
            if k == 0:
                func_init_agent(src, tsrc, last, b, i)
            func_send(src, dst, tsrc, tdst, ring, ring_sent, last, drop, sctrl, sscal, counts,
                      b, i, k, t, count)

    @ti.kernel
    def kernel_sampled_followers(
            src: f64_3, dst: f64_3, tsrc: f64_2, params: f64_3, leader_offset: f64_2,
            indptr: i32_1, indices: i32_1, a0: f64_1, scal: f64_1, ctrl: i64_1, stats: f64_2,
            rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4, rec_terr: f64_3, rec_lerr: f64_3,
            held: f64_3, ring: f64_4, ring_sent: f64_3, last: f64_3, ge: f64_2, drop: i64_2,
            members: i64_1, sctrl: i64_1, sscal: f64_1, counts: f64_2, gmask: i64_1,
            lstate: f64_2, fp: pack):
        k = ti.cast(ctrl[CTRL.k_start], ti.i32)
        count = ti.select(k < ctrl[CTRL.n_steps], 1, 0)
        j = func_record_index(k, ctrl[CTRL.n_steps], ctrl[CTRL.rec_interval])
        t = ti.cast(k, ti.f64) * scal[SCAL.dt]
        for b, q in ti.ndrange(src.shape[0], src.shape[1] - 1):
            i = q + 1
            if k == 0:
                func_init_links(src, tsrc, indptr, indices, a0, held, ge, members, sctrl, sscal,
                                gmask, lstate, b, i)
            func_arrive(indptr, indices, a0, held, ring, ring_sent, ge, drop, members, sctrl,
                        sscal, counts, gmask, lstate, b, i, k, count)
            et_i, el_i, u_i, total = func_follower_step(
                src, dst, tsrc, params, leader_offset, indptr, indices, a0, scal, rec_agents,
                rec_u, rec_s, rec_terr, rec_lerr, held, last, drop, sctrl, gmask, lstate, b, i,
                scal[SCAL.dt], j, k, t, fs, fp)
            ti.atomic_max(stats[b, STATS.max_et2], et_i)
            ti.atomic_max(stats[b, STATS.max_el2], el_i)
            ti.atomic_max(stats[b, STATS.peak_u], u_i)
            if not ti.abs(total) <= OVERFLOW:
                stats[b, STATS.bad] = 1.0

    return kernel_sampled_leader, kernel_sampled_send, kernel_sampled_followers
