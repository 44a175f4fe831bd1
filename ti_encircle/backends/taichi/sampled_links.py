"""The links of the sampled scheme's Taichi kernels (docs/sampled.md): the exchange's parameters
by name, a follower's link slots, their start, and the arrivals over them.

A follower i's incoming links are the CSR entries ``indptr[i-1] .. indptr[i] - 1`` (senders
``indices[q] + 1``) and its leader link, slot ``nnz + i - 1`` (weight ``a_i0``), the slot
layout of :mod:`ti_encircle.features.communication.links`. With a schedule of graphs
(``communication.switching: {kind: schedule}``) the CSR is the union of the schedule's graphs
and ``gmask[q]`` says which graphs hold entry q. With switching by proximity (``SCTRL.proximity
= 1``) the CSR is the union of the members' current proximity graphs, rebuilt by the host
between chunks (:mod:`.sampled_graph`), and ``lstate[b, e]`` says what link e is to member b:

* :data:`HELD`: in b's graph, and it holds a message (or the sender's value at t = 0);
* :data:`FRESH`: it entered b's graph at this switch step (the host marks it; the kernel starts
  its Gilbert-Elliott chain and makes it :data:`WAITING`, :func:`func_fresh_links`);
* :data:`WAITING`: in b's graph, but nothing received over it yet: it carries packets but adds
  nothing to the follower's sums until one is delivered;
* :data:`OFF`: not in b's graph (it carries nothing and adds nothing).
"""

import taichi as ti

from ...core.columns import Columns
from ...core.streams import CH_GE_INITIAL, CH_GE_TRANSITION, CH_LOSS
from ...problem.build import PHI
from .stages import func_reference_state
from .streams import func_link_noise, func_uniform_pair

__all__ = ["SCTRL", "SSCAL", "SCOUNT", "HELD", "FRESH", "WAITING", "OFF", "func_slot",
           "func_perfect", "func_holds", "func_init_links", "func_fresh_links", "func_arrive"]

#: The exchange's integers (an int64 array) and floats (float64), by name.
SCTRL = Columns("sampled control", ("period", "trigger", "delay", "depth", "noisy",
                                     "loss_model", "noise_seed", "loss_seed", "graph_period",
                                     "n_graphs", "proximity"), dtype="int64")
SSCAL = Columns("sampled scalars", ("constant", "decaying", "rate", "std_p", "std_v", "std_a",
                                    "p", "p_gb", "p_bg", "loss_good", "loss_bad", "pi_bad"))
#: Per member: messages sent, packets carried, packets delivered (steps 0 .. n_steps - 1).
SCOUNT = Columns("sampled counts", ("messages", "carried", "delivered"))
#: ``lstate`` codes of a link under switching by proximity (module docstring).
HELD, FRESH, WAITING, OFF = 0, 1, 2, 3


@ti.func
def func_slot(indptr: ti.template(), indices: ti.template(), a0: ti.template(),
              gmask: ti.template(), sctrl: ti.template(), lstate: ti.template(), b, i, q, k):
    """Link slot of follower i's q-th incoming link (``indptr[i-1] <= q <= indptr[i]``, the
    last its leader link): (slot e, sender j, weight w; w = 0: not a link of member b's graph
    at step k: a schedule's inactive graph, :func:`ti_encircle.problem.sampling.schedule_links`,
    or a proximity link :data:`OFF` for b)."""
    e = q
    j = 0
    wgt = 1.0
    if q < indptr[i]:
        j = indices[q] + 1
        if sctrl[SCTRL.n_graphs] > 1:  # one graph: every entry is in it
            g = (k // ti.cast(sctrl[SCTRL.graph_period], ti.i32)) % ti.cast(
                sctrl[SCTRL.n_graphs], ti.i32)
            if (gmask[q] >> ti.cast(g, ti.i64)) & 1 == 0:
                wgt = 0.0
        if sctrl[SCTRL.proximity] == 1:
            if lstate[b, e] > OFF - 0.5:
                wgt = 0.0
    else:
        e = indptr[indptr.shape[0] - 1] + i - 1
        wgt = a0[i - 1]
    return e, j, wgt


@ti.func
def func_perfect(sctrl: ti.template()):
    """Whether every link is perfect (no noise, loss or delay, one fixed graph): then what a
    link holds is always its sender's last message, ``held[b, e] == last[b, j]`` (both take the
    ring's message of the exchange where j sent; a dropout only stops links that are no longer
    read), so the followers read ``last`` and nothing is copied into ``held``."""
    return (sctrl[SCTRL.noisy] == 0 and sctrl[SCTRL.loss_model] == 0
            and sctrl[SCTRL.delay] == 0 and sctrl[SCTRL.n_graphs] == 1
            and sctrl[SCTRL.proximity] == 0)


@ti.func
def func_holds(sctrl: ti.template(), lstate: ti.template(), b, e):
    """Whether link e of member b holds a message its receiver may use (always, but for a
    proximity link that has received nothing since it appeared)."""
    ok = True
    if sctrl[SCTRL.proximity] == 1:
        ok = lstate[b, e] < 0.5
    return ok


@ti.func
def func_init_links(src: ti.template(), tsrc: ti.template(), indptr: ti.template(),
                    indices: ti.template(), a0: ti.template(), held: ti.template(),
                    ge: ti.template(), members: ti.template(), sctrl: ti.template(),
                    sscal: ti.template(), gmask: ti.template(), lstate: ti.template(), b, i):
    """Before step 0: follower i's links hold the senders' values at t = 0; their
    Gilbert-Elliott chains start in the stationary law (step word 0)."""
    for q in range(indptr[i - 1], indptr[i] + 1):
        e, j, wgt = func_slot(indptr, indices, a0, gmask, sctrl, lstate, b, i, q, 0)
        for c in range(12):
            v = 0.0
            if j == 0:
                v = func_reference_state(tsrc, src, b, c)
            else:
                v = src[b, j, PHI + c]
            held[b, e, c] = v
        if sctrl[SCTRL.loss_model] == 2:
            u0 = func_uniform_pair(sctrl[SCTRL.loss_seed], members[b], 0, i, j, CH_GE_INITIAL)
            ge[b, e] = ti.select(u0[0] < sscal[SSCAL.pi_bad], 1.0, 0.0)


@ti.func
def func_fresh_links(indptr: ti.template(), indices: ti.template(), ge: ti.template(),
                     members: ti.template(), sctrl: ti.template(), sscal: ti.template(),
                     lstate: ti.template(), b, i, k):
    """Switching by proximity, at a switch step k: follower i's links that entered member b's
    graph (:data:`FRESH`) become :data:`WAITING`, their Gilbert-Elliott chains started in the
    stationary law with step word k (the step the link appeared)."""
    if sctrl[SCTRL.proximity] == 1 and k % ti.cast(sctrl[SCTRL.graph_period], ti.i32) == 0:
        for q in range(indptr[i - 1], indptr[i]):
            if lstate[b, q] > FRESH - 0.5 and lstate[b, q] < FRESH + 0.5:
                lstate[b, q] = ti.cast(WAITING, ti.f64)
                if sctrl[SCTRL.loss_model] == 2:
                    u0 = func_uniform_pair(sctrl[SCTRL.loss_seed], members[b], k, i,
                                           indices[q] + 1, CH_GE_INITIAL)
                    ge[b, q] = ti.select(u0[0] < sscal[SSCAL.pi_bad], 1.0, 0.0)


@ti.func
def func_arrive(indptr: ti.template(), indices: ti.template(), a0: ti.template(),
                held: ti.template(), ring: ti.template(), ring_sent: ti.template(),
                ge: ti.template(), drop: ti.template(), members: ti.template(),
                sctrl: ti.template(), sscal: ti.template(), counts: ti.template(),
                gmask: ti.template(), lstate: ti.template(), b, i, k, count):
    """Step 3 for follower i at step k: the messages of instant ``e = k - D`` arrive over its
    live links (loss, then noise, with step word e); a delivered one replaces what it holds
    (a proximity link that was :data:`WAITING` then holds it)."""
    func_fresh_links(indptr, indices, ge, members, sctrl, sscal, lstate, b, i, k)
    period = ti.cast(sctrl[SCTRL.period], ti.i32)
    e_k = k - ti.cast(sctrl[SCTRL.delay], ti.i32)
    if e_k >= 0 and e_k % period == 0:
        slot = (e_k // period) % ti.cast(sctrl[SCTRL.depth], ti.i32)
        mem = members[b]
        for q in range(indptr[i - 1], indptr[i] + 1):
            e, j, wgt = func_slot(indptr, indices, a0, gmask, sctrl, lstate, b, i, q, k)
            if wgt > 0.0 and k < drop[b, i] and k < drop[b, j] and ring_sent[b, slot, j] > 0.5:
                lost = 0
                u = ti.Vector.zero(ti.f64, 2)
                if sctrl[SCTRL.loss_model] != 0:  # no loss: no draw
                    u = func_uniform_pair(sctrl[SCTRL.loss_seed], mem, e_k, i, j, CH_LOSS)
                if sctrl[SCTRL.loss_model] == 1:
                    lost = ti.select(u[0] < sscal[SSCAL.p], 1, 0)
                elif sctrl[SCTRL.loss_model] == 2:
                    mv = func_uniform_pair(sctrl[SCTRL.loss_seed], mem, e_k, i, j,
                                           CH_GE_TRANSITION)
                    if ge[b, e] > 0.5:
                        lost = ti.select(u[0] < sscal[SSCAL.loss_bad], 1, 0)
                        ge[b, e] = ti.select(mv[0] >= sscal[SSCAL.p_bg], 1.0, 0.0)
                    else:
                        lost = ti.select(u[0] < sscal[SSCAL.loss_good], 1, 0)
                        ge[b, e] = ti.select(mv[0] < sscal[SSCAL.p_gb], 1.0, 0.0)
                if lost == 0 and not func_perfect(sctrl):  # perfect: ``last`` is read instead
                    nz = ti.Vector.zero(ti.f64, 12)
                    if sctrl[SCTRL.noisy] == 1:
                        nz = func_link_noise(sctrl[SCTRL.noise_seed], mem, e_k, i, j,
                                             sscal[SSCAL.std_p], sscal[SSCAL.std_v],
                                             sscal[SSCAL.std_a])
                    for c in ti.static(range(12)):
                        held[b, e, c] = ring[b, slot, j, c] + nz[c]
                    if sctrl[SCTRL.proximity] == 1:
                        lstate[b, e] = ti.cast(HELD, ti.f64)
                if count == 1:
                    counts[b, SCOUNT.carried] += 1.0
                    counts[b, SCOUNT.delivered] += ti.cast(1 - lost, ti.f64)
