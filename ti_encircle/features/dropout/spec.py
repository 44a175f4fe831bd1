"""Follower dropout (issue 13): who stops communicating when, the slots after it, and the report.

A :class:`DropoutSpec` (``CommSpec.dropout``) holds the ``communication.dropout`` section in
numbers. Both backends read from it, per ensemble member b (stream member number
``CommSpec.members(B)[b]``):

* :meth:`DropoutSpec.drop_steps`: (B, N) int64, the first outer step at which agent i is silent
  (:data:`NEVER` for the leader and for followers that never drop out). From that step on every
  link into and out of the follower is gone and so is its pin: it is removed from H.
* :meth:`DropoutSpec.slot_changes`: with ``reassign: true``, the slot angles of the remaining
  followers from each dropout step on (the r-th remaining follower, in number order, takes
  ``2 pi r / N'``, N' the remaining agents with the leader; the leader keeps slot 0). Without
  reassign the remaining followers keep their slots ``2 pi i / N``.
* :func:`dropout_report`: per member, the dropout times, the followers that dropped, and whether
  the remaining graph stays connected and pinned (Assumption 2.1), with the followers cut off
  from the leader (:func:`ti_encircle.features.communication.links.check_graph`).

The random form ``{rate: lambda, seed: S}`` draws follower i's failure time
``-ln(u_i) / lambda`` from the stream of (S, member) (:func:`~ti_encircle.features.communication.links.random_dropout`):
members draw independent failure times, reproducibly, however an ensemble is split.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..communication.links import DropoutEvent, check_graph, dropout_step, random_dropout

__all__ = ["NEVER", "DropoutSpec", "dropout_spec", "dropout_report", "graph_edges"]

#: The drop step of an agent that never drops out (past every run's last step).
NEVER = 2**62


@dataclass(frozen=True)
class DropoutSpec:
    """The ``communication.dropout`` section in numbers.

    Attributes
    ----------
    events : tuple of (int, float)
        Explicit ``(follower, t)`` pairs (follower 1..M, t in s), shared by every member; empty for
        the random form.
    rate : float
        lambda of the random form, 1/s per follower (0: the explicit form).
    seed : int
        Stream seed of the random form.
    reassign : bool
        Whether the remaining followers spread evenly over the ring.
    n_followers : int
        M.
    dt, t_final : float
        ``integration.dt`` and ``integration.t_final``, s.
    """

    events: tuple = ()
    rate: float = 0.0
    seed: int = 0
    reassign: bool = False
    n_followers: int = 0
    dt: float = 1.0
    t_final: float = 0.0

    def member_events(self, member: int) -> list[DropoutEvent]:
        """The dropouts of stream member ``member``, sorted by (t, follower)."""
        if self.rate > 0:
            return random_dropout(self.rate, self.seed, self.n_followers, self.t_final,
                                  int(member))
        return sorted(DropoutEvent(float(t), int(f)) for f, t in self.events)

    def drop_steps(self, members) -> np.ndarray:
        """(B, N) int64: the first step at which each agent of each member is silent.

        Parameters
        ----------
        members : array_like
            (B,) stream member numbers (``CommSpec.members``).
        """
        members = np.atleast_1d(np.asarray(members, np.int64))
        out = np.full((len(members), self.n_followers + 1), NEVER, np.int64)
        for b, mem in enumerate(members):
            for ev in self.member_events(int(mem)):
                out[b, ev.follower] = dropout_step(ev.t, self.dt)
        return out

    def flying_at(self, member: int, step: int) -> tuple[np.ndarray, np.ndarray]:
        """The agents still flying at ``step`` and their slots then.

        Returns
        -------
        active : numpy.ndarray of bool, shape (N,)
            Agents not silent at ``step`` (the leader always).
        offsets : numpy.ndarray, shape (N,)
            Each agent's slot relative to the leader's (rad): ``2 pi i / N``, or with
            ``reassign`` the remaining followers evenly spaced again (the dropped keep theirs).
        """
        steps = self.drop_steps([member])[0]
        active = steps > int(step)
        active[0] = True
        m = self.n_followers
        offsets = 2 * math.pi * np.arange(m + 1) / (m + 1)
        if self.reassign and not active.all():
            alive = np.flatnonzero(active[1:]) + 1
            offsets[alive] = 2 * math.pi * np.arange(1, len(alive) + 1) / (len(alive) + 1)
        return active, offsets

    def slot_changes(self, member: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
        """With ``reassign``: ``(step, cos, sin)`` per distinct dropout step, (N,) each, the
        slot angles every agent has from that step on ([] without reassign)."""
        if not self.reassign:
            return []
        m = self.n_followers
        steps = self.drop_steps([member])[0]
        out = []
        for k in sorted(set(int(s) for s in steps[1:] if s < NEVER)):
            alive = np.flatnonzero(steps[1:] > k) + 1  # followers still there at step k
            ang = 2 * math.pi * np.arange(m + 1) / (m + 1)  # the dropped keep theirs
            ang[0] = 0.0
            ang[alive] = 2 * math.pi * np.arange(1, len(alive) + 1) / (len(alive) + 1)
            out.append((k, np.cos(ang), np.sin(ang)))
        return out


def dropout_spec(comm, n_followers: int, dt: float, t_final: float) -> DropoutSpec | None:
    """The :class:`DropoutSpec` of a ``communication`` section, or None without dropout."""
    d = getattr(comm, "dropout", None)
    if d is None:
        return None
    rate = float(getattr(d, "rate", 0.0) or 0.0)
    events = tuple((int(e.follower), float(e.t)) for e in comm.dropout_events())
    if rate <= 0 and not events:
        return None
    return DropoutSpec(events=events, rate=rate, seed=int(getattr(d, "seed", 0) or 0),
                       reassign=bool(comm.reassign), n_followers=int(n_followers), dt=float(dt),
                       t_final=float(t_final))


def graph_edges(indptr, indices) -> np.ndarray:
    """(E, 2) follower edges (numbers 1..M, i < j) of a CSR follower graph."""
    indptr = np.asarray(indptr, np.int64)
    rows = np.repeat(np.arange(1, len(indptr), dtype=np.int64), np.diff(indptr))
    cols = np.asarray(indices, np.int64) + 1
    keep = rows < cols
    return np.stack([rows[keep], cols[keep]], axis=1)


def dropout_report(spec: DropoutSpec, edges, a0, members) -> list[list[dict]]:
    """Per member, one entry per dropout step: what is left of Assumption 2.1.

    Parameters
    ----------
    spec : DropoutSpec
    edges : array_like
        (E, 2) follower edges, numbers 1..M.
    a0 : array_like
        (M,) pinning weights a_i0.
    members : array_like
        (B,) stream member numbers.

    Returns
    -------
    list of list of dict
        Per member, in time order: ``t`` (s, the step at which they fall silent times dt),
        ``step``, ``followers`` (those that dropped then), ``remaining`` (count),
        ``connected`` (the remaining follower graph), ``pinned`` (every component has a pinned
        follower), ``cut_off`` (remaining followers with no path to the leader),
        ``components`` (count) and ``lambda_min_h`` (0 when some are cut off).
    """
    out = []
    for mem in np.atleast_1d(np.asarray(members, np.int64)):
        steps = spec.drop_steps([int(mem)])[0]
        entries = []
        for k in sorted(set(int(s) for s in steps[1:] if s < NEVER)):
            now = (np.flatnonzero(steps == k)).tolist()
            gone = (np.flatnonzero(steps[1:] <= k) + 1).tolist()
            g = check_graph(spec.n_followers, edges, a0, gone)
            entries.append({"t": k * spec.dt, "step": k, "followers": now,
                            "remaining": len(g.remaining), "connected": bool(g.connected),
                            "pinned": not g.cut_off and bool(g.remaining),
                            "cut_off": g.cut_off, "components": len(g.components),
                            "lambda_min_h": float(g.lambda_min_h)})
        out.append(entries)
    return out
