"""The numbers of the sampled scheme's message exchange (``integration.scheme: sampled``,
docs/sampled.md): the period T_s in steps and the event trigger, for both backends.

:func:`sampled_spec` reads ``communication.period`` and ``communication.trigger`` (absent: one
message every step, periodic) and returns a :class:`SampledSpec` for a run whose resolved
scheme is ``sampled``, None for the others (which refuse the two keys with their YAML paths).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

__all__ = ["TRIGGER_NONE", "TRIGGER_THRESHOLD", "SampledSpec", "sampled_spec",
           "MAX_SCHEDULE_GRAPHS", "schedule_links", "schedule_log", "proximity_log",
           "proximity_pairs"]

#: ``SampledSpec.trigger_kind`` codes (also the Taichi kernel's).
TRIGGER_NONE, TRIGGER_THRESHOLD = 0, 1


@dataclass(frozen=True)
class SampledSpec:
    """The exchange of the sampled scheme.

    Attributes
    ----------
    period_steps : int
        P = T_s / dt >= 1: the exchange instants are the steps k with k mod P = 0.
    trigger_kind : int
        :data:`TRIGGER_NONE` (every agent sends at every instant) or :data:`TRIGGER_THRESHOLD`.
    constant, decaying, rate : float
        The threshold ``constant + decaying exp(-rate t)`` on ``max |estimate - last sent|``
        (units of the broadcast values; rate in 1/s).
    """

    period_steps: int = 1
    trigger_kind: int = TRIGGER_NONE
    constant: float = 0.0
    decaying: float = 0.0
    rate: float = 0.0

    def threshold(self, t: float) -> float:
        """The trigger threshold at time ``t`` (s); -1 without a trigger (always send)."""
        if self.trigger_kind == TRIGGER_NONE:
            return -1.0
        return self.constant + self.decaying * float(np.exp(-self.rate * t))

    @property
    def coef(self) -> np.ndarray:
        """(5,) float64 ``(period_steps, trigger_kind, constant, decaying, rate)`` for a kernel."""
        return np.array([self.period_steps, self.trigger_kind, self.constant, self.decaying,
                         self.rate], np.float64)


def sampled_spec(cfg, scheme: str) -> SampledSpec | None:
    """The :class:`SampledSpec` of a configuration whose resolved scheme is ``scheme``.

    Raises
    ------
    ConfigError
        ``communication.period`` or ``communication.trigger`` given while ``scheme`` is not
        ``sampled`` (e.g. ``auto`` resolved otherwise).
    """
    from ..features.communication.config import sampled_only
    from ..features.communication.links import delay_steps

    comm = getattr(cfg, "communication", None)
    if scheme != "sampled":
        if comm is not None:
            errs = [sampled_only(f"communication.{part}", scheme)
                    for part in ("period", "trigger") if getattr(comm, part) is not None]
            if errs:
                raise ConfigError(errs)
        return None
    dt = float(cfg.integration.dt)
    period = 1 if comm is None or comm.period is None else delay_steps(comm.period, dt)
    trig = None if comm is None else comm.trigger
    if trig is None:
        return SampledSpec(period_steps=max(1, period))
    return SampledSpec(period_steps=max(1, period), trigger_kind=TRIGGER_THRESHOLD,
                       constant=float(trig.constant), decaying=float(trig.decaying),
                       rate=float(trig.rate))


#: The most graphs of a schedule the sampled scheme takes (one bit each of an int64 mask),
#: defined with the switching feature that refuses more.
from ..features.switching.feature import MAX_SCHEDULE_GRAPHS  # noqa: E402


def schedule_links(problem):
    """The follower links of a sampled run: its CSR and, per CSR entry, which graphs hold it.

    Without switching, and with switching by proximity (whose graphs the backends rebuild
    from the positions, docs/sampled.md): the problem's CSR, every entry in graph 0 of 1. With
    ``communication.switching: {kind: schedule}``: the CSR of the **union** of the schedule's
    graphs (rows sorted), each entry's bit g set where graph g holds it; graph
    ``(k // period) mod G`` is active at step k (docs/sampled.md, "Switching graphs").

    Returns
    -------
    indptr, indices : ndarray of int32, shapes (M + 1,), (nnz,)
    mask : ndarray of int64, shape (nnz,)
    period, n_graphs : int
        Steps a graph stays active (``n_steps + 1`` without switching, ``every`` with switching
        by proximity) and G.
    """
    sw = None if problem.comm is None else problem.comm.switching
    if sw is None or sw.kind == "proximity":
        nnz = len(problem.indices)
        return (np.asarray(problem.indptr, np.int32), np.asarray(problem.indices, np.int32),
                np.ones(nnz, np.int64),
                int(problem.n_steps) + 1 if sw is None else int(sw.period), 1)
    m = int(problem.n_followers)
    keys, bits = [], []
    for g, e in enumerate(sw.graphs):
        e = np.asarray(e, np.int64).reshape(-1, 2) - 1
        keys.append(np.concatenate([e[:, 0] * m + e[:, 1], e[:, 1] * m + e[:, 0]]))
        bits.append(np.full(2 * len(e), 1 << g, np.int64))
    key = np.concatenate(keys) if keys else np.zeros(0, np.int64)
    bit = np.concatenate(bits) if bits else np.zeros(0, np.int64)
    uniq, inv = np.unique(key, return_inverse=True)
    mask = np.zeros(len(uniq), np.int64)
    np.bitwise_or.at(mask, inv, bit)
    rows, cols = uniq // m, uniq % m
    indptr = np.zeros(m + 1, np.int64)
    np.cumsum(np.bincount(rows, minlength=m), out=indptr[1:])
    return indptr.astype(np.int32), cols.astype(np.int32), mask, int(sw.period), len(sw.graphs)


def schedule_log(problem, batch: int, drop_steps=None):
    """The graph record (``RawRun.switching``, (B,) str) of a sampled run with a schedule: its
    graphs do not depend on the state, so the record is replayed from the schedule (every
    switch step ``0, period, ...`` up to ``n_steps``, as the explicit scheme's). None without
    switching and with switching by proximity (whose record the backends keep as they rebuild
    its graphs)."""
    sw = None if problem.comm is None else problem.comm.switching
    if sw is None or sw.kind == "proximity":
        return None
    from ..features.switching.spec import GraphLogs

    log = GraphLogs(sw, problem.record_steps, problem.n_steps, batch, drop_steps)
    for k in range(0, int(problem.n_steps) + 1, int(sw.period)):
        log.switch(k, [sw.graphs[(k // sw.period) % len(sw.graphs)]] * batch)
    return log.finish()


def proximity_log(problem, batch: int, drop_steps=None):
    """An empty graph record for a sampled run that switches by proximity: the backend calls
    its ``switch(k, edges)`` as it rebuilds each member's graph and ``finish()`` at the end
    (the record of :func:`schedule_log`, kept as the run goes)."""
    from ..features.switching.spec import GraphLogs

    return GraphLogs(problem.comm.switching, problem.record_steps, problem.n_steps, batch,
                     drop_steps)


def proximity_pairs(positions, radius: float):
    """(E, 2) follower pairs (numbers 1..M, i < j) closer than ``radius`` (m), from the dense
    distances of ``positions`` (M, 2) m: the graph a sampled run that switches by proximity
    takes in the reference."""
    from ..features.switching.numpy import dense_proximity_edges

    return dense_proximity_edges(positions, radius)

