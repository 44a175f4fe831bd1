"""Taichi kernel of the sampled scheme (``integration.scheme = "sampled"``, docs/sampled.md).

The implicit scheme's step (:mod:`.implicit`) with its global observer solve replaced by each
follower's closed-form solve against what it **holds**: the messages it last received from its
neighbours (and, pinned, from the leader), exchanged every ``communication.period`` (P steps),
optionally only when an agent's trigger fires, and carried by links with noise, loss, delay,
dropout and switching graphs (the links: :mod:`.sampled_links`). Per member and outer step k:
the target and the leader step (as the implicit scheme: they depend on no follower); at an
exchange instant every agent whose trigger fires writes its message (a follower its observers
at k, the leader ``ref+`` at k+1) into the ring; the messages sent at ``e = k - D`` arrive over
the live links (loss and noise drawn with step word e, :mod:`.streams`) and replace what the
receivers hold; then each follower solves its inclusion (:func:`.observer_solve.func_local_root`)
and its sliding mode (:func:`.implicit.func_implicit_smc`).
O(N + E) a step. The NumPy reference is :mod:`ti_encircle.backends.numpy.sampled`, written
independently. The fused launch's kernel is in :mod:`.sampled_kernel`.
"""

import taichi as ti

from ...problem.build import BETA, COS, PHI, PSI, SIN
from .implicit import func_implicit_smc
from .layout import OVERFLOW, SCAL
from .observer_solve import func_local_root
from .sampled_links import (SCOUNT, SCTRL, SSCAL, func_arrive, func_holds, func_init_links,
                            func_perfect, func_slot)
from .stage import pack_of
from .stages import (
    func_follower_errors,
    func_leader_errors,
    func_observer_drift,
    func_observer_errors,
    func_reference_state,
    func_target_dynamics,
)

__all__ = ["SCTRL", "SSCAL", "SCOUNT", "func_pass_sampled"]

i64_2 = ti.types.ndarray(dtype=ti.i64, ndim=2)


@ti.func
def func_message(src: ti.template(), tsrc: ti.template(), dst: ti.template(), tdst: ti.template(),
                 b, i, c):
    """Column c of agent i's message: a follower's observer at k (``src``), the leader's
    ``ref+`` (10) at k+1 (``tdst``, ``dst``)."""
    v = 0.0
    if i == 0:
        v = func_reference_state(tdst, dst, b, c)
    else:
        v = src[b, i, PHI + c]
    return v


@ti.func
def func_init_agent(src: ti.template(), tsrc: ti.template(), last: ti.template(), b, i):
    """Before step 0: agent i has last sent its exact value at t = 0."""
    for c in range(12):
        v = 0.0
        if i == 0:
            v = func_reference_state(tsrc, src, b, c)
        else:
            v = src[b, i, PHI + c]
        last[b, i, c] = v


@ti.func
def func_send(src: ti.template(), dst: ti.template(), tsrc: ti.template(), tdst: ti.template(),
              ring: ti.template(), ring_sent: ti.template(), last: ti.template(),
              drop: ti.template(), sctrl: ti.template(), sscal: ti.template(),
              counts: ti.template(), b, i, k, t, count):
    """Step 2 for agent i at step k: at an exchange instant its message into the ring, and
    whether it sends (the trigger; a silent agent never does). ``count``: add to ``counts``."""
    period = ti.cast(sctrl[SCTRL.period], ti.i32)
    if k % period == 0:
        slot = (k // period) % ti.cast(sctrl[SCTRL.depth], ti.i32)
        thr = -1.0
        if sctrl[SCTRL.trigger] == 1:
            thr = sscal[SSCAL.constant] + sscal[SSCAL.decaying] * ti.exp(-sscal[SSCAL.rate] * t)
        moved = 0.0
        for c in ti.static(range(12)):
            v = func_message(src, tsrc, dst, tdst, b, i, c)
            ring[b, slot, i, c] = v
            moved = ti.max(moved, ti.abs(v - last[b, i, c]))
        send = 0
        if k < drop[b, i] and (thr < 0.0 or k == 0 or moved > thr):
            send = 1
        ring_sent[b, slot, i] = ti.cast(send, ti.f64)
        if send == 1:
            for c in ti.static(range(12)):
                last[b, i, c] = ring[b, slot, i, c]
            if count == 1:
                counts[b, SCOUNT.messages] += 1.0


@ti.func
def func_exchange(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                  tdst: ti.template(), indptr: ti.template(), indices: ti.template(),
                  a0: ti.template(), held: ti.template(), ring: ti.template(),
                  ring_sent: ti.template(), last: ti.template(), ge: ti.template(),
                  drop: ti.template(), members: ti.template(), sctrl: ti.template(),
                  sscal: ti.template(), counts: ti.template(), gmask: ti.template(),
                  lstate: ti.template(), b, k, t, count):
    """Steps 2-3 of the module docstring for member b at step k, agent after agent (the fused
    launch; the per-step launch runs the same pieces in parallel, :mod:`.sampled_step`)."""
    n = src.shape[1]
    if k == 0:
        for i in range(1, n):
            func_init_links(src, tsrc, indptr, indices, a0, held, ge, members, sctrl, sscal,
                            gmask, lstate, b, i)
        for i in range(n):
            func_init_agent(src, tsrc, last, b, i)
    for i in range(n):
        func_send(src, dst, tsrc, tdst, ring, ring_sent, last, drop, sctrl, sscal, counts, b, i,
                  k, t, count)
    for i in range(1, n):
        func_arrive(indptr, indices, a0, held, ring, ring_sent, ge, drop, members, sctrl, sscal,
                    counts, gmask, lstate, b, i, k, count)


@ti.func
def func_follower_solve(src: ti.template(), dst: ti.template(), params: ti.template(),
                        indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                        scal: ti.template(), held: ti.template(), last: ti.template(),
                        drop: ti.template(), sctrl: ti.template(), gmask: ti.template(),
                        lstate: ti.template(), b, i, k, h):
    """Step 4: follower i's observer inclusion (9), (16) with what it holds, into ``dst``:
    ``c_i = sum_e w_e held_e``, ``d_i = sum_e w_e`` over its live links (both ends talking at
    k), the closed-form root of :func:`.observer_solve.func_local_root`, ``o = (z + c_i) / d_i``;
    with no link left, z = 0 and the drift alone. Returns the sum of the values written."""
    cc = ti.Vector.zero(ti.f64, 12)
    d = 0.0
    perfect = func_perfect(sctrl)
    if k < drop[b, i]:
        for q in range(indptr[i - 1], indptr[i] + 1):
            e, j, wgt = func_slot(indptr, indices, a0, gmask, sctrl, lstate, b, i, q, k)
            if wgt > 0.0 and k < drop[b, j] and func_holds(sctrl, lstate, b, e):
                d += wgt
                if perfect:
                    for c in ti.static(range(12)):
                        cc[c] += wgt * last[b, j, c]
                else:
                    for c in ti.static(range(12)):
                        cc[c] += wgt * held[b, e, c]
    total = 0.0
    r = scal[SCAL.r]
    for c in ti.static(range(12)):
        w = src[b, i, PHI + c] + h * func_observer_drift(src, r, scal[SCAL.r_sign], b, i, c)
        o = w
        if d > 0.0:
            g1 = params[b, i, 6 * (c // 6) + (c % 6) // 2]
            g2 = params[b, i, 6 * (c // 6) + BETA + (c % 6) // 2]
            z = func_local_root(w - cc[c] / d, d, h, g1, g2)
            o = (z + cc[c]) / d
        dst[b, i, PHI + c] = o
        total += o
    return total


@ti.func
def func_leader_step(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                     tdst: ti.template(), params: ti.template(), leader_offset: ti.template(),
                     scal: ti.template(), rec_target: ti.template(), rec_agents: ti.template(),
                     rec_u: ti.template(), rec_s: ti.template(), b, h, j, t, fs: ti.template(),
                     fp: ti.template()):
    """Step 1 for member b: the records of the target and the leader at index j (j >= 0), the
    target (2) and the leader's implicit SMC (18), (21), as the implicit scheme. Returns
    (|u_0|_inf, total)."""
    total = 0.0
    if j >= 0:
        for c in ti.static(range(6)):
            rec_target[b, j, c] = tsrc[b, c]
            rec_agents[b, j, 0, c] = src[b, 0, c]
    total += func_target_dynamics(tsrc, tdst, scal[SCAL.r], b, h)
    for S in ti.static(fs.target_step):
        S.target_step(pack_of(fp, S), tsrc, tdst, scal[SCAL.r], b, h, t)
    e = ti.Vector.zero(ti.f64, 6)
    off0 = ti.Vector([tdst[b, 4], tdst[b, 5]])
    ff = ti.Vector.zero(ti.f64, 2)
    if ti.static(fs.has_leader_implicit):
        e, off0, ff = fs.leader_implicit.leader_implicit(
            pack_of(fp, fs.leader_implicit), src, tsrc, tdst, params, leader_offset, scal[SCAL.r],
            b, t, h)
    else:
        e = func_leader_errors(src, tsrc, leader_offset, b)
    u, s, tot = func_implicit_smc(src, dst, params, scal, b, 0, e, off0, h,
                                  ti.static(fs.has_leader_implicit), ff, t, fs, fp)
    total += tot
    if j >= 0:
        for c in ti.static(range(2)):
            rec_u[b, j, 0, c] = u[c]
            rec_s[b, j, 0, c] = s[c]
    return ti.max(ti.abs(u[0]), ti.abs(u[1])), total


@ti.func
def func_follower_step(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                       params: ti.template(), leader_offset: ti.template(),
                       indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                       scal: ti.template(), rec_agents: ti.template(), rec_u: ti.template(),
                       rec_s: ti.template(), rec_terr: ti.template(), rec_lerr: ti.template(),
                       held: ti.template(), last: ti.template(), drop: ti.template(),
                       sctrl: ti.template(), gmask: ti.template(), lstate: ti.template(), b, i,
                       h, j, k, t, fs: ti.template(), fp: ti.template()):
    """Step 4 for follower i: its observers against what it holds, then its SMC (19)-(21)
    against the new observers; its records at index j. Returns (et2, el2, |u_i|_inf, total),
    the observer errors 0 once it has dropped out."""
    total = 0.0
    if j >= 0:
        for c in ti.static(range(6)):
            rec_agents[b, j, i, c] = src[b, i, c]
    total += func_follower_solve(src, dst, params, indptr, indices, a0, scal, held, last, drop,
                                 sctrl, gmask, lstate, b, i, k, h)
    e_i = func_follower_errors(src, params, b, i)
    co = params[b, i, COS]
    si = params[b, i, SIN]
    off = ti.Vector.zero(ti.f64, 2)  # phi_a+ + R (a_hat+ - phi_a+)
    dx = dst[b, i, PSI + 4] - dst[b, i, PHI + 4]
    dy = dst[b, i, PSI + 5] - dst[b, i, PHI + 5]
    off[0] = dst[b, i, PHI + 4] + (co * dx - si * dy)
    off[1] = dst[b, i, PHI + 5] + (si * dx + co * dy)
    ff_i = ti.Vector.zero(ti.f64, 2)
    for S in ti.static(fs.feedforward):
        ff_i = ff_i + S.feedforward(pack_of(fp, S), src, params, leader_offset, scal[SCAL.r], b,
                                    i, t)
    u_i, s_i, tot_i = func_implicit_smc(src, dst, params, scal, b, i, e_i, off, h,
                                        ti.static(fs.has_feedforward), ff_i, t, fs, fp)
    total += tot_i
    et_i, el_i = func_observer_errors(src, tsrc, b, i)
    if k >= drop[b, i]:  # a dropped follower leaves the observer metrics
        et_i = 0.0
        el_i = 0.0
    if j >= 0:
        for c in ti.static(range(2)):
            rec_u[b, j, i, c] = u_i[c]
            rec_s[b, j, i, c] = s_i[c]
        rec_terr[b, j, i - 1] = ti.sqrt(et_i)
        rec_lerr[b, j, i - 1] = ti.sqrt(el_i)
        for S in ti.static(fs.record):
            S.record(pack_of(fp, S), src, tsrc, b, j, i)
    return et_i, el_i, ti.max(ti.abs(u_i[0]), ti.abs(u_i[1])), total


@ti.func
def func_pass_sampled(src: ti.template(), dst: ti.template(), tsrc: ti.template(),
                      tdst: ti.template(), params: ti.template(), leader_offset: ti.template(),
                      indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                      scal: ti.template(), rec_target: ti.template(), rec_agents: ti.template(),
                      rec_u: ti.template(), rec_s: ti.template(), rec_terr: ti.template(),
                      rec_lerr: ti.template(), held: ti.template(), ring: ti.template(),
                      ring_sent: ti.template(), last: ti.template(), ge: ti.template(),
                      drop: ti.template(), members: ti.template(), sctrl: ti.template(),
                      sscal: ti.template(), counts: ti.template(), gmask: ti.template(),
                      lstate: ti.template(), b, h, j, k, final, t, fs: ti.template(),
                      fp: ti.template()):
    """One sampled step of member b (module docstring), agent after agent; returns (et2, el2,
    umax, bad) as the implicit pass. The features' hooks act as in the implicit step."""
    et2 = 0.0
    el2 = 0.0
    umax, total = func_leader_step(src, dst, tsrc, tdst, params, leader_offset, scal, rec_target,
                                   rec_agents, rec_u, rec_s, b, h, j, t, fs, fp)
    func_exchange(src, dst, tsrc, tdst, indptr, indices, a0, held, ring, ring_sent, last, ge,
                  drop, members, sctrl, sscal, counts, gmask, lstate, b, k, t, 1 - final)
    for i in range(1, src.shape[1]):
        et_i, el_i, u_i, tot_i = func_follower_step(
            src, dst, tsrc, params, leader_offset, indptr, indices, a0, scal, rec_agents, rec_u,
            rec_s, rec_terr, rec_lerr, held, last, drop, sctrl, gmask, lstate, b, i, h, j, k, t,
            fs, fp)
        et2 = ti.max(et2, et_i)
        el2 = ti.max(el2, el_i)
        umax = ti.max(umax, u_i)
        total += tot_i
    bad = ti.select(ti.abs(total) <= OVERFLOW, 0, 1)
    return et2, el2, umax, bad
