"""Switching graphs (issue 13): the ``communication.switching`` section in numbers, and the graph
record both backends keep (docs/communication.md, "Switching graphs").

A :class:`SwitchingSpec` (``CommSpec.switching``) says when the follower graph changes and, for a
schedule, which graph is active:

* ``kind = "schedule"``: the graphs of ``graphs`` in turn, graph ``(k // dwell_steps) mod n``
  active at outer step k (:func:`ti_encircle.features.communication.links.schedule_index`);
* ``kind = "proximity"``: at every step k that is a multiple of ``every`` the follower graph is
  rebuilt from the followers' positions at the start of that step: followers closer than
  ``radius`` are linked (:func:`ti_encircle.features.communication.links.proximity_edges`). Each ensemble
  member has its own positions and so its own graph.

Pinning is kept fixed (``a0``, from ``topology.pinned``): the leader's links are not proximity
links (docs/communication.md explains why).

:class:`GraphLogs` is the record of one member's graph over the run, fed by the backend at every
switch step with the member's edges (both backends build the edges independently and feed the
same record): the events at which the follower graph's connectivity or the set of followers
cut off from the leader changes (each with the component count and lambda_min(H)) and, at the recorded samples, the
active graph's connectivity and lambda_min(H). :meth:`GraphLogs.to_json` gives it as the
(B,) string statistic ``switching_log`` that :mod:`ti_encircle.features.communication.report` reads.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..communication.links import check_graph

__all__ = ["SwitchingSpec", "switching_spec", "GraphLogs", "graph_states", "lambda_min",
           "row_abs_sum", "DENSE_LIMIT"]


@dataclass(frozen=True)
class SwitchingSpec:
    """The ``communication.switching`` section in numbers.

    Attributes
    ----------
    kind : {"schedule", "proximity"}
    n_followers : int
        M.
    a0 : numpy.ndarray
        (M,) pinning weights a_i0 (kept fixed).
    period : int
        Steps between switch steps: ``every`` (proximity) or ``dwell / dt`` (schedule).
    radius : float
        R_c, m (proximity).
    graphs : tuple of numpy.ndarray
        Schedule: per graph its (E, 2) int64 edges, follower numbers 1..M, i < j, sorted.
    dt : float
        ``integration.dt``, s.
    """

    kind: str
    n_followers: int
    a0: np.ndarray
    period: int
    radius: float = 0.0
    graphs: tuple = ()
    dt: float = 1.0

    def is_switch(self, k: int) -> bool:
        """Whether the graph is (re)built at outer step k (k = 0 included)."""
        return k % self.period == 0

    def next_switch(self, k: int) -> int:
        """The first switch step after step k."""
        return (k // self.period + 1) * self.period

    def graph_index(self, k: int) -> int:
        """Schedule: the graph active at step k."""
        from ..communication.links import schedule_index

        return schedule_index(k, self.dt, self.period * self.dt, len(self.graphs))


def switching_spec(comm, cfg) -> SwitchingSpec | None:
    """The :class:`SwitchingSpec` of a ``communication`` section (None without switching).

    Parameters
    ----------
    comm : CommunicationConfig
    cfg : ScenarioConfig
        For M, ``integration.dt`` and the fixed pinning (``topology.pinned``).
    """
    sw = getattr(comm, "switching", None)
    if sw is None:
        return None
    from ...topology.families import cached_edges, normalise_edges
    from ...topology.matrix import build_topology

    m = int(cfg.followers.count)
    dt = float(cfg.integration.dt)
    a0 = np.asarray(build_topology(cfg).a0, np.float64)
    if sw.kind == "proximity":
        return SwitchingSpec("proximity", m, a0, int(sw.every), radius=float(sw.radius), dt=dt)
    graphs = []
    for g in sw.graphs:
        e, _ = cached_edges(g.kind, m, g.resolved_params(m), g.edges)
        graphs.append(normalise_edges(e, m))
    return SwitchingSpec("schedule", m, a0, int(round(float(sw.dwell) / dt)), graphs=tuple(graphs),
                         dt=dt)


def row_abs_sum(n_followers: int, edges, a0) -> float:
    """max_i (2 d_i + a_i0) of a follower graph: the row sum bound of the sub-step rule."""
    deg = np.bincount(np.asarray(edges, np.int64).reshape(-1), minlength=n_followers + 1)[1:]
    return float(np.max(2.0 * deg + np.asarray(a0))) if n_followers else 0.0


#: Largest M for which lambda_min(H) is taken from a batched dense eigenvalue solve; above
#: it, per member, :func:`ti_encircle.features.communication.links.check_graph` (shift-invert).
DENSE_LIMIT = 400


def graph_states(n_followers: int, edge_sets, a0, dropped_sets) -> list[tuple]:
    """(connected, components, cut_off) of several follower graphs at once (no eigenvalue): one
    connected-components pass over their block-diagonal union.

    Parameters
    ----------
    n_followers : int
        M.
    edge_sets : list of array_like
        Per graph its (E, 2) follower edges, numbers 1..M.
    a0 : array_like
        (M,) pinning weights.
    dropped_sets : list of tuple of int
        Per graph the followers removed.

    Returns
    -------
    list of tuple
        Per graph ``(connected, components, cut_off)``, ``cut_off`` a tuple of follower numbers
        with no path to the leader.
    """
    m, nb = n_followers, len(edge_sets)
    alive = np.ones((nb, m), bool)
    for b, d in enumerate(dropped_sets):
        if len(d):
            alive[b, np.asarray(d, np.int64) - 1] = False
    rows, cols = [], []
    for b, e in enumerate(edge_sets):
        e = np.asarray(e, np.int64).reshape(-1, 2) - 1
        ok = alive[b, e[:, 0]] & alive[b, e[:, 1]]
        rows.append(e[ok, 0] + b * m)
        cols.append(e[ok, 1] + b * m)
    r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    adj = sp.csr_matrix((np.ones(len(r)), (r, c)), shape=(nb * m, nb * m))
    _, label = connected_components(adj, directed=False)
    label = label.reshape(nb, m)
    pins = alive & (np.asarray(a0)[None, :] > 0)
    pinned = np.zeros(nb * m, bool)
    pinned[label[pins]] = True
    cut = alive & ~pinned[label]
    out = []
    for b in range(nb):
        comps = np.unique(label[b, alive[b]]).size
        out.append((comps <= 1, int(comps), tuple((np.flatnonzero(cut[b]) + 1).tolist())))
    return out


def lambda_min(n_followers: int, graphs, a0) -> list[float]:
    """lambda_min(H) = lambda_min(L + diag(a_i0)) on the remaining followers of several graphs,
    each ``(edges, dropped)``; batched dense eigenvalues up to :data:`DENSE_LIMIT` followers (a
    dropped follower's row and column are decoupled with a large diagonal, so they do not enter
    the smallest eigenvalue)."""
    m = n_followers
    if not graphs:
        return []
    if m > DENSE_LIMIT:
        return [float(check_graph(m, e, a0, d).lambda_min_h) for e, d in graphs]
    h = np.zeros((len(graphs), m, m))
    big = 1e9
    for b, (e, d) in enumerate(graphs):
        e = np.asarray(e, np.int64).reshape(-1, 2) - 1
        alive = np.ones(m, bool)
        if len(d):
            alive[np.asarray(d, np.int64) - 1] = False
        e = e[alive[e[:, 0]] & alive[e[:, 1]]]
        hb = h[b]
        np.add.at(hb, (e[:, 0], e[:, 1]), -1.0)
        np.add.at(hb, (e[:, 1], e[:, 0]), -1.0)
        deg = -hb.sum(axis=1)
        hb[np.arange(m), np.arange(m)] = np.where(alive, deg + np.asarray(a0), big)
    with _one_blas_thread():
        return [float(v) for v in np.linalg.eigvalsh(h)[:, 0]]


def _one_blas_thread():
    """One BLAS thread for the small eigenvalue problems: beside the engine's own threads a
    threaded OpenBLAS was measured 17x slower on (16, 100, 100) matrices (2 loaded cores)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - the dependency is declared
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(1, user_api="blas")


class GraphLogs:
    """The record of every member's follower graph over a run (see the module docstring).

    Parameters
    ----------
    spec : SwitchingSpec
    record_steps : array_like
        (R,) the recorded outer steps.
    n_steps : int
        The run's outer steps (the record covers steps 0 .. n_steps).
    batch : int
        B, the members.
    drop_steps : array_like, optional
        (B, N) each member's first silent step per agent (``CommSpec.drop_steps``); a dropped
        follower leaves the graph (and its pin) from that step on.
    """

    def __init__(self, spec: SwitchingSpec, record_steps, n_steps: int, batch: int,
                 drop_steps=None):
        self.spec = spec
        self.n_steps = int(n_steps)
        self.rec = np.asarray(record_steps, np.int64)
        self.drop = None if drop_steps is None else np.asarray(drop_steps, np.int64)
        b, r = int(batch), len(self.rec)
        self.batch = b
        self.s_conn = np.ones((b, r), bool)
        self.s_comp = np.ones((b, r), np.int64)
        self.s_cut = np.zeros((b, r), np.int64)
        self.s_lam = np.full((b, r), np.nan)
        self.events: list[list[dict]] = [[] for _ in range(b)]
        self.changes = np.zeros(b, np.int64)  # switch steps at which the edge set changed
        self.steps_held = np.zeros(b, np.int64)  # steps 0 .. n_steps - 1 with Assumption 2.1
        self.cur: list = [None] * b  # per member [k, edges, dropped, state, lam]
        self.keys: list = [None] * b

    def _dropped(self, b: int, k: int) -> tuple:
        if self.drop is None:
            return ()
        return tuple((np.flatnonzero(self.drop[b, 1:] <= k) + 1).tolist())

    def _lams(self, members) -> None:
        """lambda_min(H) of the given members' current graphs (where not yet known)."""
        need = [b for b in members if self.cur[b][4] is None]
        cut = [b for b in need if self.cur[b][3][2]]
        for b in cut:  # some follower has no path to the leader: H is singular
            self.cur[b][4] = 0.0
        rest = [b for b in need if not self.cur[b][3][2]]
        for b, v in zip(rest, lambda_min(self.spec.n_followers,
                                          [(self.cur[b][1], self.cur[b][2]) for b in rest],
                                          self.spec.a0)):
            self.cur[b][4] = v

    def _close(self, members, k_next) -> None:
        """End the current epochs of ``members`` at step ``k_next`` (one value or per member)."""
        ends = np.broadcast_to(np.asarray(k_next, np.int64), (len(members),))
        with_samples = []
        for b, kn in zip(members, ends):
            k = self.cur[b][0]
            if (self.rec >= k).any() and ((self.rec >= k) & (self.rec < kn)).any():
                with_samples.append(b)
        self._lams(with_samples)
        for b, kn in zip(members, ends):
            k, _, _, state, lam = self.cur[b]
            if state[0] and not state[2]:
                self.steps_held[b] += max(0, min(int(kn), self.n_steps) - k)
            at = (self.rec >= k) & (self.rec < kn)
            if at.any():
                self.s_conn[b, at] = state[0]
                self.s_comp[b, at] = state[1]
                self.s_cut[b, at] = len(state[2])
                self.s_lam[b, at] = lam

    def _open(self, members, k: int, edges, dropped) -> None:
        """New epochs of ``members`` from step k on (their previous ones closed)."""
        states = graph_states(self.spec.n_followers, edges, self.spec.a0, dropped)
        changed = []
        for b, e, d, st in zip(members, edges, dropped, states):
            prev = self.cur[b]
            self.cur[b] = [k, e, d, st, None]
            if prev is None or (prev[3][0], prev[3][2]) != (st[0], st[2]):  # connected, cut off
                changed.append(b)
        self._lams(changed)
        for b in changed:
            _, _, _, st, lam = self.cur[b]
            self.events[b].append({"t": k * self.spec.dt, "step": int(k),
                                   "connected": bool(st[0]), "components": int(st[1]),
                                   "cut_off": list(st[2]), "lambda_min_h": float(lam)})

    def _drops_until(self, k_end: int) -> None:
        """Per member, the epochs of its dropouts after its current epoch began and before
        ``k_end`` (the graph stays, the remaining followers change)."""
        if self.drop is None:
            return
        for b in range(self.batch):
            if self.cur[b] is None:
                continue
            for d in sorted(set(int(s) for s in self.drop[b, 1:] if self.cur[b][0] < s < k_end)):
                e = self.cur[b][1]
                self._close([b], d)
                self._open([b], d, [e], [self._dropped(b, d)])

    def switch(self, k: int, edge_sets) -> None:
        """Every member's graph from switch step k on: per member (E_b, 2) follower edges 1..M."""
        members = list(range(self.batch))
        sets = [np.asarray(e, np.int64).reshape(-1, 2) for e in edge_sets]
        if self.cur[0] is not None:
            self._drops_until(k)
            self._close(members, k)
        for b, e in enumerate(sets):
            key = e.tobytes()
            if self.keys[b] is not None and key != self.keys[b]:
                self.changes[b] += 1
            self.keys[b] = key
        self._open(members, k, sets, [self._dropped(b, k) for b in members])

    def finish(self) -> np.ndarray:
        """Close the record at the run's end; (B,) str, :meth:`to_json` per member."""
        self._drops_until(self.n_steps + 1)
        self._close(list(range(self.batch)), self.n_steps + 1)
        return np.array([self.to_json(b) for b in range(self.batch)])

    def to_json(self, b: int) -> str:
        """Member b's record as one JSON string: ``events`` (as above), ``changes`` (switch
        steps at which the edge set changed), ``steps_held`` (outer steps 0 .. n_steps - 1 on
        which Assumption 2.1 held) and ``n_steps``, and per recorded sample ``samples``:
        ``connected`` (0/1), ``components``, ``cut_off`` (count), ``lambda_min_h``."""
        return json.dumps({
            "events": self.events[b], "changes": int(self.changes[b]),
            "steps_held": int(self.steps_held[b]), "n_steps": self.n_steps,
            "samples": {"connected": self.s_conn[b].astype(int).tolist(),
                        "components": self.s_comp[b].tolist(), "cut_off": self.s_cut[b].tolist(),
                        "lambda_min_h": [None if not np.isfinite(v) else float(v)
                                         for v in self.s_lam[b]]}})
