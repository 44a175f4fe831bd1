"""The engine's switching graphs (issue 13): the follower graph rebuilt on the host between
segments of a run (docs/communication.md, "Switching graphs").

At every switch step k (:meth:`.spec.SwitchingSpec.is_switch`) the host stops
the run (the fused launch ends its chunk there, :meth:`EngineSwitching.chunk_end`), takes each
member's graph (the schedule's active graph, or the proximity graph of the member's follower
positions at the start of step k, :func:`ti_encircle.features.communication.links.proximity_edges`) and
writes one CSR for the whole ensemble: the **union** of the members' graphs. A link of the
union that is not in member b's graph is marked ``OFF`` in ``deliv[b]``; one that is in it
now and was not at the previous switch is marked ``FRESH`` (it starts as at k = 0); the others
keep their held values, Gilbert-Elliott states and ``deliv`` (carried to the new slots by
their (receiver, sender) pair, :func:`ti_encircle.features.communication.links.carry_link_state`). The
kernels are unchanged between switches, so each member sums over its own graph
(:func:`ti_encircle.features.communication.taichi.func_comm_residuals` skips ``OFF`` links) while the CSR arrays stay shared.
The sub-step rule's row sum bound becomes each member's own ``max_i (2 d_i + a_i0)`` in the
fused launch (``ccount[b, LINK_COUNT.row_sum]``), so that member b of an ensemble takes the
sub-steps of its single run, and the largest over the members in the per-step launch
(``scal[SCAL.row_sum]``; that launch takes one sub-step count for all members).
"""

from __future__ import annotations

import numpy as np

from .spec import GraphLogs, row_abs_sum
from ..communication.links import carry_link_state, link_endpoints, proximity_edges
from ..communication import taichi as C
from ...backends.taichi.layout import SCAL

__all__ = ["EngineSwitching", "union_csr"]


def union_csr(n_followers: int, edge_sets) -> tuple[np.ndarray, np.ndarray]:
    """The CSR (indptr (M + 1,), indices (nnz,), int32, sorted within rows) of the union of
    some undirected follower graphs, each (E, 2) follower numbers 1..M."""
    m = n_followers
    e = np.concatenate([np.asarray(x, np.int64).reshape(-1, 2) for x in edge_sets] or
                       [np.zeros((0, 2), np.int64)])
    key = np.unique(np.concatenate([(e[:, 0] - 1) * m + (e[:, 1] - 1),
                                    (e[:, 1] - 1) * m + (e[:, 0] - 1)]))
    rows, cols = key // m, key % m
    indptr = np.zeros(m + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=m), out=indptr[1:])
    return indptr.astype(np.int32), cols.astype(np.int32)


def _pair_keys(m: int, a, b) -> np.ndarray:
    a, b = np.asarray(a, np.int64), np.asarray(b, np.int64)
    return np.minimum(a, b) * (m + 1) + np.maximum(a, b)


class EngineSwitching:
    """The switching state of one engine run (one per :class:`ti_encircle.features.communication.host.CommBuffers`).

    Parameters
    ----------
    pb : Problem
        With ``pb.comm.switching`` set.
    """

    def __init__(self, pb):
        self.spec = pb.comm.switching
        self.batch, self.m = pb.batch, pb.n_followers
        self.a0 = np.asarray(pb.a0, np.float64)
        drop = pb.comm.drop_steps(pb.batch, pb.n_agents) if pb.comm.dropout is not None else None
        self.logs = GraphLogs(self.spec, pb.record_steps, pb.n_steps, pb.batch, drop)
        self.active = None  # (B, E) bool: slot e in member b's graph (leader slots: True)
        self.rebuilds = 0

    def chunk_end(self, k: int, k_end: int) -> int:
        """``k_end`` cut at the next switch step after step k."""
        return min(k_end, self.spec.next_switch(k))

    def member_edges(self, k: int, state: np.ndarray, which) -> list[np.ndarray]:
        """Per member its (E_b, 2) follower edges from step k on.

        Parameters
        ----------
        state : numpy.ndarray
            (2, B, N, 20) the run's double buffer.
        which : array_like
            (B,) which half holds member b's state at the start of step k.
        """
        sp_ = self.spec
        if sp_.kind == "schedule":
            g = sp_.graphs[sp_.graph_index(k)]
            return [g] * self.batch
        return [proximity_edges(np.asarray(state[int(w), b, 1:, 0:2], np.float64), sp_.radius)
                for b, w in enumerate(which)]

    def apply(self, k: int, buf, which, cb) -> bool:
        """At a switch step k, the members' graphs into ``buf`` (its ``indptr``, ``indices``,
        ``scal[SCAL.row_sum]`` and the communication arrays); True where the arrays were replaced
        (a fused launch must rebuild its argument tuple), False at other steps. ``cb``: the run's
        :class:`~.comm_buffers.CommBuffers`."""
        if not self.spec.is_switch(k):
            return False
        edges = self.member_edges(k, buf.state, which)
        self.logs.switch(k, edges)
        m = self.m
        indptr, indices = union_csr(m, edges)
        nnz = int(indptr[-1])
        new_r, new_s = link_endpoints(indptr, indices[:nnz])
        old_nnz = int(buf.indptr[-1])
        old_r, old_s = link_endpoints(buf.indptr, buf.indices[:old_nnz])
        csr_part = np.arange(len(new_r)) < nnz
        slot_key = _pair_keys(m, new_r, new_s)
        active = np.ones((self.batch, len(new_r)), bool)
        span = (m + 1) ** 2  # one key range per member: all members in one search
        mine = np.concatenate([b * span + _pair_keys(m, e[:, 0], e[:, 1])
                               for b, e in enumerate(edges)])
        slots = (np.arange(self.batch)[:, None] * span + slot_key[None, :nnz]).ravel()
        active[:, :nnz] = np.isin(slots, mine).reshape(self.batch, nnz)
        same = (len(indptr) == len(buf.indptr) and np.array_equal(indptr, buf.indptr)
                and np.array_equal(indices[:nnz], buf.indices[:old_nnz]))
        if self.active is None:
            was = np.ones_like(active) if same else np.zeros_like(active)
            was[:, ~csr_part] = True
        elif same:
            was = self.active
        else:
            was = carry_link_state(old_r, old_s, new_r, new_s, self.active, False)
        if not same:
            cb.held = carry_link_state(old_r, old_s, new_r, new_s, cb.held, 0.0)
            cb.ge = np.ascontiguousarray(carry_link_state(old_r, old_s, new_r, new_s, cb.ge, 0))
            cb.deliv = np.ascontiguousarray(
                carry_link_state(old_r, old_s, new_r, new_s, cb.deliv, C.FRESH))
            cb.noise = np.zeros_like(cb.held)
            buf.indptr = indptr
            buf.indices = indices if nnz else np.zeros(1, np.int32)
            self.rebuilds += 1
        d = cb.deliv
        d[active & ~was] = C.FRESH
        d[~active] = C.OFF
        self.active = active
        rows = [row_abs_sum(m, e, self.a0) for e in edges]
        C.LINK_COUNT.view(cb.ccount).row_sum = rows  # the fused launch: each member its own
        buf.scal[SCAL.row_sum] = max(rows)  # the per-step launch: the largest
        return not same

    def logs_json(self) -> np.ndarray:
        """(B,) str: each member's graph record (:meth:`.spec.GraphLogs.finish`)."""
        return self.logs.finish()
