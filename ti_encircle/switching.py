"""Switching graphs (issue 13): the ``communication.switching`` section in numbers, and the graph
record both backends keep (docs/communication.md, "Switching graphs").

A :class:`SwitchingSpec` (``CommSpec.switching``) says when the follower graph changes and, for a
schedule, which graph is active:

* ``kind = "schedule"``: the graphs of ``graphs`` in turn, graph ``(k // dwell_steps) mod n``
  active at outer step k (:func:`ti_encircle.topology.links.schedule_index`);
* ``kind = "proximity"``: at every step k that is a multiple of ``every`` the follower graph is
  rebuilt from the followers' positions at the start of that step: followers closer than
  ``radius`` are linked (:func:`ti_encircle.topology.links.proximity_edges`). Each ensemble
  member has its own positions and so its own graph.

Pinning is kept fixed (``a0``, from ``topology.pinned``): the leader's links are not proximity
links (docs/communication.md explains why).

:class:`GraphLog` is the record of one member's graph over the run, fed by the backend at every
switch step with the member's edges (both backends build the edges independently and feed the
same record): the events at which the state of Assumption 2.1 changes (connected, components,
the followers cut off from the leader; with lambda_min(H)) and, at the recorded samples, the
active graph's connectivity and lambda_min(H). :meth:`GraphLog.to_json` gives it as the
(B,) string statistic ``switching_log`` that :mod:`ti_encircle.comm_report` reads.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .topology.links import check_graph

__all__ = ["SwitchingSpec", "switching_spec", "GraphLog", "graph_state", "row_abs_sum"]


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
        from .topology.links import schedule_index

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
    from .topology.families import cached_edges, normalise_edges
    from .topology.matrix import build_topology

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


def graph_state(n_followers: int, edges, a0, dropped=()) -> tuple:
    """(connected, components, cut_off) of the follower graph without ``dropped``: cheap (no
    eigenvalue), what :class:`GraphLog` compares between switch steps."""
    m = n_followers
    alive = np.ones(m, bool)
    d = np.asarray(list(dropped), np.int64)
    alive[d - 1] = False
    e = np.asarray(edges, np.int64).reshape(-1, 2)
    e = e[alive[e[:, 0] - 1] & alive[e[:, 1] - 1]]
    adj = sp.coo_matrix((np.ones(len(e)), (e[:, 0] - 1, e[:, 1] - 1)), shape=(m, m)).tocsr()
    n, label = connected_components(adj, directed=False)
    keep = np.flatnonzero(alive)
    comps = np.unique(label[keep]).size
    pinned = np.zeros(n, bool)
    pinned[label[keep[np.asarray(a0)[keep] > 0]]] = True
    cut = (keep[~pinned[label[keep]]] + 1).tolist()
    return comps <= 1, comps, tuple(cut)


class GraphLog:
    """The record of one member's follower graph over a run (see the module docstring).

    Parameters
    ----------
    spec : SwitchingSpec
    record_steps : array_like
        (R,) the recorded outer steps.
    n_steps : int
        The run's outer steps (the record covers steps 0 .. n_steps).
    drop_steps : array_like, optional
        (N,) the member's first silent step per agent (``CommSpec.drop_steps``); a dropped
        follower leaves the graph (and its pin) from that step on.
    """

    def __init__(self, spec: SwitchingSpec, record_steps, n_steps: int, drop_steps=None):
        self.spec = spec
        self.n_steps = int(n_steps)
        self.rec = np.asarray(record_steps, np.int64)
        self.drop = None if drop_steps is None else np.asarray(drop_steps, np.int64)
        r = len(self.rec)
        self.s_conn = np.ones(r, bool)
        self.s_comp = np.ones(r, np.int64)
        self.s_cut = np.zeros(r, np.int64)
        self.s_lam = np.full(r, np.nan)
        self.events: list[dict] = []
        self.changes = 0  # switch steps at which the edge set changed
        self.steps_held = 0  # outer steps 0 .. n_steps - 1 on which Assumption 2.1 held
        self._cur = None  # (k, edges, dropped, state)
        self._key = None

    def _dropped(self, k: int) -> tuple:
        if self.drop is None:
            return ()
        return tuple((np.flatnonzero(self.drop[1:] <= k) + 1).tolist())

    def _epoch(self, k: int, edges, dropped) -> None:
        state = graph_state(self.spec.n_followers, edges, self.spec.a0, dropped)
        prev = self._cur
        if prev is not None:
            self._close(k)
        lam = None
        if prev is None or prev[3] != state:
            g = check_graph(self.spec.n_followers, edges, self.spec.a0, dropped)
            lam = float(g.lambda_min_h)
            self.events.append({"t": k * self.spec.dt, "step": int(k), "connected": bool(state[0]),
                                "components": int(state[1]), "cut_off": list(state[2]),
                                "lambda_min_h": lam})
        self._cur = (k, edges, dropped, state, lam)

    def _close(self, k_next: int) -> None:
        k, edges, dropped, state, lam = self._cur
        held = state[0] and not state[2]
        self.steps_held += max(0, min(k_next, self.n_steps) - k) if held else 0
        at = (self.rec >= k) & (self.rec < k_next)
        if at.any():
            if lam is None:
                lam = float(check_graph(self.spec.n_followers, edges, self.spec.a0,
                                        dropped).lambda_min_h)
            self.s_conn[at] = state[0]
            self.s_comp[at] = state[1]
            self.s_cut[at] = len(state[2])
            self.s_lam[at] = lam

    def switch(self, k: int, edges) -> None:
        """The member's graph from switch step k on: (E, 2) follower edges 1..M (i < j)."""
        e = np.asarray(edges, np.int64).reshape(-1, 2)
        if self._cur is not None:
            self._drops_until(k)
        key = e.tobytes()
        if self._key is not None and key != self._key:
            self.changes += 1
        self._key = key
        self._epoch(k, e, self._dropped(k))

    def _drops_until(self, k_end: int) -> None:
        """Epochs of the dropouts after the current epoch's start and before step k_end."""
        if self.drop is None:
            return
        k0, edges = self._cur[0], self._cur[1]
        for d in sorted(set(int(s) for s in self.drop[1:] if k0 < s < k_end)):
            self._epoch(d, edges, self._dropped(d))

    def finish(self) -> str:
        """Close the record at the run's end (step n_steps); returns :meth:`to_json`."""
        self._drops_until(self.n_steps + 1)
        self._close(self.n_steps + 1)
        return self.to_json()

    def to_json(self) -> str:
        """The record as one JSON string: ``events`` (as above), ``changes`` (switch steps at
        which the edge set changed), ``steps_held`` (outer steps 0 .. n_steps - 1 on which
        Assumption 2.1 held) and ``n_steps``, and per recorded sample ``samples``:
        ``connected`` (0/1), ``components``, ``cut_off`` (count), ``lambda_min_h``."""
        return json.dumps({
            "events": self.events, "changes": int(self.changes),
            "steps_held": int(self.steps_held), "n_steps": self.n_steps,
            "samples": {"connected": self.s_conn.astype(int).tolist(),
                        "components": self.s_comp.tolist(), "cut_off": self.s_cut.tolist(),
                        "lambda_min_h": [None if not np.isfinite(v) else float(v)
                                         for v in self.s_lam]}})
