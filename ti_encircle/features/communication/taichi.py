"""Taichi device helpers of imperfect communication (issue 13): the links of a step, the received
neighbour sums, the delay ring's slots, dropout (the loss rules are in :mod:`.taichi_loss`).

Per link and step, the rules of :mod:`.numpy` (written separately) on the
streams of :mod:`ti_encircle.backends.taichi.streams`. Link slots and layouts are those of :mod:`.links`.
"""

import numpy as np
import taichi as ti

from ...core.columns import Columns
from ...backends.taichi.stages import func_observer_residuals
from ...core.streams import CH_BERNOULLI, CH_GE_INITIAL, CH_GE_TRANSITION, CH_LOSS
from .links import BAD
from .taichi_loss import func_bernoulli_bits, func_ge_move
from ...backends.taichi.streams import (func_link_noise, func_philox4x32, func_receiver_noise,
                                        func_u52)


@ti.func
def func_ring_write_slot(k, depth):
    """Taichi :func:`ring_write_slot`."""
    return k % depth


@ti.func
def func_ring_read_slot(k, depth):
    """Taichi :func:`ring_read_slot`."""
    return (k + 1) % depth


# ----------------------------------------------------------------------------- the step's links
#: ``cctrl`` (int64), by name: ``on`` (1: imperfect links), ``noisy``, ``loss_model``, the
#: ``noise_seed`` and ``loss_seed``, ``delay_steps`` (the delay D in steps), ``depth`` (the
#: ring's depth L, 0 without delay), ``dropout`` and ``switching`` (1: on), as
#: :class:`~.spec.CommSpec` names
#: them. With dropout the (B, N) first silent steps of every agent follow, from
#: ``cctrl[LINK_CTRL.drop_steps]`` on (``b N + i``; :meth:`.spec.CommSpec.drop_steps`).
LINK_CTRL = Columns("communication control", ("on", "noisy", "loss_model", "noise_seed",
                                              "loss_seed", "delay_steps", "depth", "dropout",
                                              "switching"),
                    dtype=np.int64, tail="drop_steps")
#: ``deliv`` of a link that is gone (its receiver or sender dropped out); the leader slot
#: ``nnz + q`` of a dropped follower q + 1 always holds it (:func:`func_comm_gone`).
DEAD = 2
#: ``deliv`` of a link of the (union) CSR that is not in the member's active graph (switching:
#: written by the host at a switch step, left alone by :func:`func_comm_step`), and of a link
#: that has just (re)appeared: it starts as at k = 0 (held = the sent value, a fresh
#: stationary Gilbert-Elliott state drawn at step k). ``.switching``, docs/communication.md.
OFF, FRESH = 3, 4
#: ``deliv`` of a delayed link that loses nothing (no ``loss`` section): the packet is the
#: sender's broadcast in the delay ring, ``ring[b, r, j]`` with r = ``ccount[b,
#: LINK_COUNT.ring_read]``, plus the step's noise; nothing is copied into ``held``.
RING = 5
#: ``ge`` bit 1 (bit 0 is the Gilbert-Elliott state): the link's packet of the next step is
#: lost, drawn one step ahead by :func:`func_comm_step`. With Bernoulli loss ``ge`` holds instead
#: the four outcomes of the block of step k + 1 (bits 1 .. 4, :func:`func_bernoulli_bits`),
#: drawn when step k + 1 opens a block (k + 1 divisible by 4) or the link is fresh.
LOST_NEXT = 2
#: ``cscal`` (float64), by name: ``noise_std`` (3 words: sigma of p, v, a); the Bernoulli ``p``;
#: the Gilbert-Elliott ``p_gb``, ``p_bg``, ``loss_good``, ``loss_bad`` (as
#: ``communication.loss`` names them) and ``pi_bad``, its stationary probability of the bad state.
LINK_SCAL = Columns("communication scalars", (("noise_std", 3), "p", "p_gb", "p_bg",
                                              "loss_good", "loss_bad", "pi_bad"))
#: ``ccount`` (B, LINK_COUNT.width) float64: packets ``delivered`` and ``sent`` over the steps
#: 0 .. n_steps - 1, and ``row_sum``, the member's row sum bound max_i (2 d_i + a_i0) of the
#: sub-step rule (its own graph under switching; ``scal[SCAL.row_sum]`` otherwise), read by the
#: fused kernel, ``ring_read``, the delay ring's slot of the step's packets (:data:`RING`),
#: ``step``, the outer step k of the links in force (the summed noise's step word, read by
#: :func:`func_comm_residuals`), and ``links``, the member's live links while none drops out or
#: switches (``nnz`` plus the pinned followers: the packets of a step of :func:`func_comm_fast`).
LINK_COUNT = Columns("communication counts", ("delivered", "sent", "row_sum", "ring_read",
                                              "step", "links"))

i32_2 = ti.types.ndarray(dtype=ti.i32, ndim=2)


@ti.func
def func_sent_value(src: ti.template(), tsrc: ti.template(), b, j, c: ti.template()):
    """Broadcast column c of agent j (topology.links, "Broadcast columns"): a follower's observer
    column, the leader's measured target state x_T (c < 6) or its own state (c >= 6)."""
    v = 0.0
    if j == 0:
        if ti.static(c < 6):
            v = tsrc[b, c]
        else:
            v = src[b, 0, c - 6]
    else:
        v = src[b, j, 6 + c]
    return v


@ti.func
def func_link_slot(indices: ti.template(), s, stop, nnz, q):
    """Link slot e and sender j of entry s of follower q + 1's walk over its links: the CSR
    entries (s < stop: e = s, j = indices[s] + 1), then its leader slot (e = nnz + q, j = 0)."""
    e = s
    j = 0
    if s < stop:
        j = indices[s] + 1
    else:
        e = nnz + q
    return e, j


@ti.func
def func_link_controls(cctrl: ti.template(), cscal: ti.template(), members: ti.template(),
                       indptr: ti.template(), b):
    """The controls of member b's links, read once a step (:func:`func_comm_step` takes them as
    values): an i64 vector (loss model, loss seed, delay D, ring depth L, noisy, dropout,
    switching, noise seed, member word, nnz) and an f64 vector (loss probability in the good and
    the bad state, Gilbert-Elliott p_gb, p_bg, pi_bad, the noise's three sigmas)."""
    model = cctrl[LINK_CTRL.loss_model]
    ictl = ti.Vector([model, cctrl[LINK_CTRL.loss_seed], cctrl[LINK_CTRL.delay_steps],
                      cctrl[LINK_CTRL.depth], cctrl[LINK_CTRL.noisy], cctrl[LINK_CTRL.dropout],
                      cctrl[LINK_CTRL.switching], cctrl[LINK_CTRL.noise_seed], members[b],
                      ti.cast(indptr[indptr.shape[0] - 1], ti.i64)], dt=ti.i64)
    p_good = cscal[LINK_SCAL.p]  # the loss probability: Bernoulli's, or by Gilbert-Elliott state
    p_bad = p_good
    if model == 2:
        p_good = cscal[LINK_SCAL.loss_good]
        p_bad = cscal[LINK_SCAL.loss_bad]
    fctl = ti.Vector([p_good, p_bad, cscal[LINK_SCAL.p_gb], cscal[LINK_SCAL.p_bg],
                      cscal[LINK_SCAL.pi_bad], cscal[LINK_SCAL.noise_std],
                      cscal[LINK_SCAL.noise_std + 1], cscal[LINK_SCAL.noise_std + 2]], dt=ti.f64)
    return ictl, fctl


@ti.func
def func_comm_step(src: ti.template(), tsrc: ti.template(), indptr: ti.template(),
                   indices: ti.template(), a0: ti.template(), cctrl: ti.template(),
                   ictl, fctl, held: ti.template(),
                   noise: ti.template(), deliv: ti.template(), ge: ti.template(),
                   ccount: ti.template(), b, q, k, ring: ti.template()):
    """Steps 1-4 of docs/communication.md ("How this plugs into the step") for the links into
    follower i = q + 1 at outer step k, from the state ``src`` at the start of the step.

    With a delay of D >= 1 steps (``cctrl[LINK_CTRL.delay_steps]``) follower i first writes its
    broadcast of step k to its row of the ring (``ring[b, k mod L, i]``, L = D + 1; the call for
    q = 0 writes the leader's row too; at k = 0 every slot, the constant history before t = 0),
    and every link sends the broadcast of step k - D (``ring[b, (k + 1) mod L, j]``, which no call of this step
    writes; at k = 0 the step-0 broadcast, read from ``src``). A delayed link then always gives
    the held value (``deliv[b, e] = 0``): the packet, fixed over the step's sub-steps.

    Per link slot e (its CSR entries, then the leader's slot nnz + q where a_i0 > 0): with a
    loss model the noise of step k into ``noise[b, e]``
    (:func:`ti_encircle.backends.taichi.streams.func_link_noise`; without one the noise is the
    receiver's summed noise, drawn in :func:`func_comm_residuals`), the loss draw (Bernoulli or
    Gilbert-Elliott, whose state, bit 0 of ``ge[b, e]``, starts in the stationary law at k = 0;
    the loss of step k + 1 is drawn at step k, bit 1 (:data:`LOST_NEXT`)), and the hold rule:
    ``held[b, e] = sent + noise`` where delivered (``deliv[b, e] = 1``) and, without a delay,
    the next packet is lost (only then is it read), unchanged where lost.
    At k = 0 ``held`` first takes the sent value. Returns the packets (sent, delivered) of
    these links, whole numbers the caller adds to ``ccount[b]`` where the step counts. With
    dropout (``cctrl[LINK_CTRL.dropout]``) a link whose receiver or sender
    is silent at step k is gone: ``deliv[b, e] = DEAD``, no draw, not counted. With switching a link the host
    marked ``OFF`` is skipped likewise, and one marked ``FRESH`` starts as at k = 0. With
    nothing drawn, lost, gone or switched (no noise, loss, dropout or switching), the links of
    a step k > 0 keep the ``deliv`` of step 0 and are only counted.
    """
    i = q + 1
    model = ictl[0]
    loss_seed = ictl[1]
    delay = ictl[2]
    depth = ictl[3]
    noisy = ictl[4]
    dropout = ictl[5]
    mem = ictl[8]
    nnz = ti.cast(ictl[9], ti.i32)
    p_good, p_bad, p_gb, p_bg = fctl[0], fctl[1], fctl[2], fctl[3]
    start = indptr[q]
    stop = indptr[q + 1]
    n_sent = 0.0
    n_deliv = 0.0
    if delay > 0:
        for w in range(ti.cast(ti.select(k == 0, depth, 1), ti.i32)):
            slot = ti.select(k == 0, w, func_ring_write_slot(k, depth))
            for a in range(ti.select(q == 0, 2, 1)):  # follower i, then (q = 0) the leader
                ag = ti.select(a == 0, i, 0)
                for c in ti.static(range(12)):
                    ring[b, slot, ag, c] = func_sent_value(src, tsrc, b, ag, c)
    read = func_ring_read_slot(k, ti.max(depth, 1))
    if delay > 0 and q == 0:  # where this step's delayed packets are (deliv = RING)
        ccount[b, LINK_COUNT.ring_read] = ti.cast(read, ti.f64)
    nag = src.shape[1]
    i_gone = 0
    if dropout == 1:  # dropout: follower i is silent from its drop step on
        i_gone = ti.select(k >= cctrl[LINK_CTRL.drop_steps + b * nag + i], 1, 0)
    link_noise = ti.select((noisy == 1) & (model != 0), 1, 0)  # noise per link (with loss)
    if k > 0 and model == 0 and dropout == 0 and ictl[6] == 0:
        # nothing drawn per link, lost, gone or switched: every link keeps the ``deliv`` of step 0
        n_sent = ti.cast(stop - start + ti.select(a0[q] > 0.0, 1, 0), ti.f64)
        n_deliv = n_sent
    else:
        for s in range(start, stop + 1):  # the CSR entries, then the leader's slot
            e, j = func_link_slot(indices, s, stop, nnz, q)
            gone = i_gone
            if dropout == 1 and j > 0:
                if k >= cctrl[LINK_CTRL.drop_steps + b * nag + j]:
                    gone = 1
            was = deliv[b, e]
            if gone == 1:  # the link is removed from H (and the pin, for the leader slot)
                deliv[b, e] = DEAD
            elif was != OFF and (s < stop or a0[q] > 0.0):  # OFF (switching): not in the graph now
                fresh = ti.select((k == 0) | (was == FRESH), 1, 0)  # a link that (re)appears
                nz = ti.Vector.zero(ti.f64, 12)
                if link_noise == 1:
                    nz = func_link_noise(ictl[7], mem, k, i, j, fctl[5], fctl[6], fctl[7])
                    for c in ti.static(range(12)):
                        noise[b, e, c] = nz[c]
                lost = 0
                if model != 0:
                    # the loss of step k was drawn at step k - 1 (``ge`` bit LOST_NEXT) except on
                    # a fresh link; the next step's is drawn now, so that a delivered packet is
                    # copied into ``held`` only where the next one is lost (the same draws)
                    word = ge[b, e]
                    st = word & 1
                    lost = (word >> 1) & 1
                    if model == 1:  # the step's bit of its block
                        lost = (word >> (1 + k % 4)) & 1
                    bern = word
                    st_next = 0
                    lost_next = 0
                    # the link's draws of this step, as bits d of ``want`` taken in turn (one
                    # call site): 0 the stationary Gilbert-Elliott state (a fresh link), 1 the
                    # loss of step k (a fresh link), 2 the chain's transition, 3 the next loss;
                    # Bernoulli: 1 and 3 draw the blocks of four steps (k, k + 1 opening one)
                    want = 8 | ti.select(fresh == 1, 2, 0)
                    if model == 2:
                        want |= 4 | ti.select(fresh == 1, 1, 0)
                    elif (k + 1) % 4 != 0:
                        want &= 2
                    while want != 0:
                        d = 3
                        if want & 1 != 0:
                            d = 0
                        elif want & 2 != 0:
                            d = 1
                        elif want & 4 != 0:
                            d = 2
                        want &= want - 1
                        ch = CH_LOSS
                        stp = k + ti.select(d == 3, 1, 0)
                        if model == 1:
                            ch = CH_BERNOULLI
                            stp = stp // 4
                        elif d == 0:
                            ch = CH_GE_INITIAL
                        elif d == 2:
                            ch = CH_GE_TRANSITION
                        w = func_philox4x32(stp, i, j, ch, loss_seed, mem)
                        u = func_u52(w[0], w[1])
                        if model == 1:
                            bern = func_bernoulli_bits(w, p_good)
                            if d == 1:
                                lost = (bern >> (1 + k % 4)) & 1
                        elif d == 0:
                            st = ti.select(u < fctl[4], 1, 0)
                        elif d == 1:
                            lost = ti.select(u < ti.select(st == BAD, p_bad, p_good), 1, 0)
                        elif d == 2:
                            st_next = func_ge_move(st, u, p_gb, p_bg)
                        else:
                            lost_next = ti.select(u < ti.select(st_next == BAD, p_bad, p_good),
                                                  1, 0)
                    if model == 1:  # the bits of the block of step k + 1
                        lost_next = (bern >> (1 + (k + 1) % 4)) & 1
                        ge[b, e] = bern
                    else:
                        ge[b, e] = st_next | (lost_next * LOST_NEXT)
                    need = ti.select(lost == 0, lost_next, fresh)  # held is read at step k + 1
                    if delay > 0:  # a delayed link reads held at this step (deliv 0)
                        need = ti.select(lost == 0, 1, fresh)
                    if need == 1:
                        v = ti.Vector.zero(ti.f64, 12)
                        if delay > 0 and k > 0:
                            for c in ti.static(range(12)):
                                v[c] = ring[b, read, j, c]
                        elif j == 0:
                            for c in ti.static(range(12)):
                                v[c] = func_sent_value(src, tsrc, b, 0, c)
                        else:
                            for c in ti.static(range(12)):
                                v[c] = src[b, j, 6 + c]
                        if lost == 0:  # delivered: with its noise (lost: as sent)
                            for c in ti.static(range(12)):
                                v[c] = v[c] + nz[c]
                        for c in ti.static(range(12)):
                            held[b, e, c] = v[c]
                    deliv[b, e] = ti.select(delay > 0, 0, 1 - lost)
                else:  # nothing is ever lost: the live value, or the ring's slot ``read`` (delay)
                    deliv[b, e] = ti.select(delay > 0, RING, 1)
                n_sent += 1.0
                n_deliv += ti.cast(1 - lost, ti.f64)
    if q == 0:  # the step word of the summed noise (drawn where it is used)
        ccount[b, LINK_COUNT.step] = ti.cast(k, ti.f64)
    return n_sent, n_deliv


@ti.func
def func_comm_live(cctrl: ti.template()):
    """1 where every link gives its sender's live broadcast at every step: no loss, delay,
    dropout or switching (noise, if any, is the summed noise of :func:`func_comm_residuals`)."""
    return ti.select((cctrl[LINK_CTRL.loss_model] == 0) & (cctrl[LINK_CTRL.delay_steps] == 0)
                     & (cctrl[LINK_CTRL.dropout] == 0) & (cctrl[LINK_CTRL.switching] == 0), 1, 0)


@ti.func
def func_comm_fast(cctrl: ti.template(), k):
    """1 where the links of step k need no pass over the followers: k > 0, no loss, delay,
    dropout or switching (every link keeps the ``deliv`` of step 0, and noise, if any, is
    drawn as the summed noise inside :func:`func_comm_residuals`)."""
    return ti.select((k > 0) & (func_comm_live(cctrl) == 1), 1, 0)


@ti.func
def func_received(state: ti.template(), target: ti.template(), held: ti.template(),
                  noise: ti.template(), ring: ti.template(), how, noisy, rd, b, e, j):
    """What link slot e (sender j) gives its receiver, a 12-vector, by its ``deliv`` code
    ``how``: the sender's live broadcast plus the step's noise (1), the delay ring's slot
    ``rd`` plus the noise (:data:`RING`), or the held value (0). Without noise (``noisy`` = 0)
    nothing is added: the zero noise would only change the sign of a zero, which the sums of
    :func:`func_comm_residuals` (started at +0) never keep."""
    got = ti.Vector.zero(ti.f64, 12)
    if how == 0:
        for c in ti.static(range(12)):
            got[c] = held[b, e, c]
    else:
        if how == 1:
            if j == 0:  # one branch a link, not one a column
                for c in ti.static(range(12)):
                    got[c] = func_sent_value(state, target, b, 0, c)
            else:
                for c in ti.static(range(12)):
                    got[c] = state[b, j, 6 + c]
        else:
            for c in ti.static(range(12)):
                got[c] = ring[b, rd, j, c]
        if noisy == 1:
            for c in ti.static(range(12)):
                got[c] = got[c] + noise[b, e, c]
    return got


@ti.func
def func_comm_residuals(state: ti.template(), target: ti.template(), indptr: ti.template(),
                        indices: ti.template(), a0: ti.template(), held: ti.template(),
                        noise: ti.template(), deliv: ti.template(), cctrl: ti.template(),
                        cscal: ti.template(), members: ti.template(), ccount: ti.template(),
                        ring: ti.template(), b, i):
    """The neighbour sums of (9) and (16) for follower i with what it received, a 12-vector:
    ``z_i = sum_j a_ij (o_i - o~_ij) + a_i0 (o_i - r~_i)``, the received value o~ the sender's
    live broadcast plus the noise of the step where the packet was delivered, the delayed
    broadcast (read from the ring) plus the noise where a delay loses nothing, the held value
    where it was lost (docs/communication.md, "Explicit scheme"). Same summation order as
    :func:`ti_encircle.backends.taichi.stages.func_observer_residuals`, which gives the sums
    where every link delivers the live value (:func:`func_comm_live`). Noise without a loss
    model enters as ``z_i -= sqrt(sum_j a_ij^2) g_i``, g_i the receiver's summed noise of the
    step ``ccount[b, LINK_COUNT.step]`` (:func:`ti_encircle.backends.taichi.streams.
    func_receiver_noise`; docs/communication.md, "Random streams"), the sum over i's live links."""
    q = i - 1
    nnz = indptr[indptr.shape[0] - 1]
    summed = ti.select((cctrl[LINK_CTRL.noisy] == 1) & (cctrl[LINK_CTRL.loss_model] == 0), 1, 0)
    noisy = cctrl[LINK_CTRL.noisy] - summed  # 1: each link's own noise (with loss)
    rd = ti.cast(ccount[b, LINK_COUNT.ring_read], ti.i32)
    z = ti.Vector.zero(ti.f64, 12)
    w2 = 0.0  # sum of a_ij^2 over i's live links: the summed noise's variance per unit sigma^2
    pin = a0[q]
    if func_comm_live(cctrl) == 1:  # every link gives the live value: the perfect sums
        z = func_observer_residuals(state, target, indptr, indices, a0, b, i)
        w2 = ti.cast(indptr[q + 1] - indptr[q], ti.f64)
        if pin > 0.0:
            w2 += pin * pin
    else:
        stop = indptr[q + 1]
        for s in range(indptr[q], stop + ti.select(pin > 0.0, 1, 0)):  # the CSR entries, the pin
            e, j = func_link_slot(indices, s, stop, nnz, q)
            how = deliv[b, e]
            if how < DEAD or how == RING:  # dropout, switching: a removed (DEAD, OFF) link adds nothing
                got = func_received(state, target, held, noise, ring, how, noisy, rd, b, e, j)
                if s < stop:
                    for c in ti.static(range(12)):
                        z[c] += state[b, i, 6 + c] - got[c]
                    w2 += 1.0
                else:
                    for c in ti.static(range(12)):
                        z[c] += pin * (state[b, i, 6 + c] - got[c])
                    w2 += pin * pin
    if summed == 1:  # noise without loss: z -= sum_j a_ij n_ij, drawn as one Gaussian a column
        g = func_receiver_noise(cctrl[LINK_CTRL.noise_seed], members[b],
                                ti.cast(ccount[b, LINK_COUNT.step], ti.i64), i,
                                cscal[LINK_SCAL.noise_std], cscal[LINK_SCAL.noise_std + 1],
                                cscal[LINK_SCAL.noise_std + 2])
        scale = ti.sqrt(w2)
        for c in ti.static(range(12)):
            z[c] -= g[c] * scale
    return z


@ti.func
def func_comm_drop_errors(deliv: ti.template(), indptr: ti.template(), b, i, et2, el2):
    """The observer errors (squared) that enter the run's metrics: 0 for a follower that has
    dropped out (its leader slot is ``DEAD``), so it is left out of the max-based settling and
    band metrics; unchanged otherwise."""
    nnz = indptr[indptr.shape[0] - 1]
    a = et2
    c = el2
    if deliv[b, nnz + i - 1] == DEAD:
        a = 0.0
        c = 0.0
    return a, c
