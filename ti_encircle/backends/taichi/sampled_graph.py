"""Switching by proximity under the sampled scheme, the engine's host side (docs/sampled.md,
"Switching by proximity").

At every switch step k (``k mod every = 0``, the explicit scheme's check instants,
:meth:`ti_encircle.features.switching.spec.SwitchingSpec.is_switch`) the host stops the run
(the fused launch ends its chunk there), takes each member's proximity graph of its follower
positions at the start of step k (:func:`ti_encircle.features.communication.links.proximity_edges`)
and writes one CSR for the whole ensemble, the **union** of the members' graphs
(:func:`ti_encircle.features.switching.taichi.union_csr`). Per member and link slot,
``lstate`` (:mod:`.sampled_links`) says what the link is to that member: a link of the union
that is not in member b's graph is ``OFF``; one that entered it at this step is ``FRESH`` (the
kernel then starts its Gilbert-Elliott chain, and the link holds nothing until a message is
delivered over it); one that stays keeps what it holds, its chain and its state, carried to
its new slot by its (receiver, sender) pair
(:func:`ti_encircle.features.communication.links.carry_link_state`). A link that leaves a
member's graph forgets what it held: if it comes back it is new again. The leader's links
(pinning is fixed) are never switched.
"""

from __future__ import annotations

import numpy as np

from ...features.communication.links import carry_link_state, link_endpoints, proximity_edges
from ...features.switching.spec import GraphLogs
from ...features.switching.taichi import union_csr
from .sampled_links import FRESH, HELD, OFF

__all__ = ["SampledProximity"]


class SampledProximity:
    """The proximity graphs of one sampled engine run (one per :class:`.schemes.SampledBuffers`).

    Parameters
    ----------
    pb : Problem
        With ``pb.comm.switching.kind == "proximity"``.
    drop : numpy.ndarray or None
        (B, N) each member's first silent step per agent (with dropout), for the graph record.
    """

    def __init__(self, pb, drop=None):
        self.spec = pb.comm.switching
        self.batch, self.m = int(pb.batch), int(pb.n_followers)
        self.logs = GraphLogs(self.spec, pb.record_steps, pb.n_steps, pb.batch, drop)
        self.rebuilds = 0

    def chunk_end(self, k: int, k_end: int) -> int:
        """``k_end`` cut at the next switch step after step k."""
        return min(k_end, self.spec.next_switch(k))

    def start(self, buf) -> None:
        """Step 0's graphs from the initial positions into ``buf`` (before the first launch):
        the links of each member's graph hold the senders' values at t = 0 (``HELD``), the
        others of the union are ``OFF``."""
        self._apply(0, buf, [0] * self.batch)

    def apply(self, k: int, buf, which) -> bool:
        """At a switch step k > 0, the members' graphs into ``buf`` (``which[b]``: the half of
        ``buf.state`` that holds member b's state); True where the arrays were replaced (the
        fused launch must rebuild its argument tuple)."""
        if k == 0 or not self.spec.is_switch(k):
            return False
        return self._apply(k, buf, which)

    def _apply(self, k: int, buf, which) -> bool:
        m = self.m
        edges = [proximity_edges(np.asarray(buf.state[int(w), b, 1:, 0:2], np.float64),
                                 self.spec.radius) for b, w in enumerate(which)]
        self.logs.switch(k, edges)
        indptr, indices = union_csr(m, edges)
        nnz = int(indptr[-1])
        new_r, new_s = link_endpoints(indptr, indices[:nnz])
        span = (m + 1) ** 2  # one key range per member: every member in one search
        mine = np.concatenate([b * span + np.asarray(e[:, 0] * (m + 1) + e[:, 1], np.int64)
                               for b, e in enumerate(edges)])
        lo, hi = np.minimum(new_r[:nnz], new_s[:nnz]), np.maximum(new_r[:nnz], new_s[:nnz])
        slots = (np.arange(self.batch)[:, None] * span + (lo * (m + 1) + hi)[None, :]).ravel()
        active = np.ones((self.batch, len(new_r)), bool)  # the leader's slots: always
        active[:, :nnz] = np.isin(slots, mine).reshape(self.batch, nnz)
        old_nnz = int(buf.indptr[-1])
        same = (k > 0 and np.array_equal(indptr, buf.indptr)
                and np.array_equal(indices[:nnz], buf.indices[:old_nnz]))
        if k == 0:
            state = np.where(active, HELD, OFF).astype(np.float64)
        elif same:
            state = buf.lstate
        else:
            old_r, old_s = link_endpoints(buf.indptr, buf.indices[:old_nnz])
            state = carry_link_state(old_r, old_s, new_r, new_s, buf.lstate, float(OFF))
            buf.held = np.ascontiguousarray(
                carry_link_state(old_r, old_s, new_r, new_s, buf.held, 0.0))
            buf.ge = np.ascontiguousarray(carry_link_state(old_r, old_s, new_r, new_s, buf.ge,
                                                           0.0))
        if k > 0:
            state[active & (state == OFF)] = FRESH
            state[~active] = OFF
        replaced = k == 0 or not same
        if replaced:
            e = len(new_r)
            buf.indptr = indptr
            buf.indices = indices if nnz else np.zeros(1, np.int32)
            buf.gmask = np.ones(max(nnz, 1), np.int64)
            if k == 0:
                buf.held = np.zeros((self.batch, max(e, 1), 12))
                buf.ge = np.zeros((self.batch, max(e, 1)))
            self.rebuilds += int(k > 0)
        buf.lstate = np.ascontiguousarray(state if len(new_r) else np.zeros((self.batch, 1)))
        return replaced

    def logs_json(self) -> np.ndarray:
        """(B,) str: each member's graph record (:meth:`~ti_encircle.features.switching.spec.
        GraphLogs.finish`)."""
        return self.logs.finish()
