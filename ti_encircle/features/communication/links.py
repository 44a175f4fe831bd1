"""The links of imperfect communication (issue 13) that need no step code: link slots, loss-rate
closed forms, the delay ring's layout, dropout schedules, graph checks and switching graphs.

The random parts are driven by :mod:`ti_encircle.core.streams` and holds no hidden state: what must
persist between steps (a Gilbert-Elliott chain's state, the last value a receiver got, the delay
history) lives in arrays whose layout is given below and which the caller owns.

Agents and links
----------------
Agents are numbered as in :mod:`ti_encircle.problem.build`: 0 the leader, 1..M the followers. A
*directed link* j -> i carries what follower i receives from j. The links of one graph, in the
order every per-link array uses (``E = nnz + M`` slots):

* slots ``0 .. nnz-1``: the CSR entries of the follower graph, row q = follower q + 1 receives
  from ``indices[e] + 1`` (the order of ``func_observer_residuals`` in :mod:`ti_encircle.backends.taichi.stages`);
* slots ``nnz + q``: the leader's link to follower q + 1 (used only where ``a_{q+1,0} > 0``).

:func:`link_endpoints` gives the (receiver, sender) of every slot; the streams are keyed by that
pair, so a link keeps its random stream when the slots are renumbered (:func:`carry_link_state`).

Broadcast columns
-----------------
What an agent sends at step k, 12 float64 (:data:`BROADCAST_COLUMNS`): a follower its observers,
``(phi_p, phi_v, phi_a)`` of (9) then ``(p_hat, v_hat, a_hat)`` of (16) (state columns 6..17);
the leader the target's state ``x_T`` it measures (what (9) compares with, (10)) then its own
``(p_0, v_0, a_0)`` (what (16) compares with). Noise (``comm_streams.link_noise``), loss, hold and
delay all act on these 12 columns.

Per-link state arrays (one row per ensemble member b)
-----------------------------------------------------
* Gilbert-Elliott state ``ge`` (B, E) int8: 0 good, 1 bad.
* held values ``held`` (B, E, 12) float64: the last value received over each link (hold rule).
* delay ring ``ring`` (B, L, N, 12) float64: per agent its last L broadcasts, see
  :func:`ring_depth`.
"""


from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ...topology.matrix import link_endpoints  # noqa: F401 - re-exported: the slots' ends

from ...core.streams import CH_DROPOUT, uniform_pair

__all__ = [
    "BROADCAST_COLUMNS", "GOOD", "BAD", "link_endpoints", "ge_stationary_bad",
    "ge_stationary_loss", "ge_rate_variance", "carry_link_state", "delay_steps", "ring_lag",
    "ring_depth", "ring_write_slot", "ring_read_slot", "DropoutEvent", "dropout_schedule",
    "random_dropout", "dropout_step", "GraphCheck", "check_graph", "proximity_edges",
    "schedule_index",
]

#: The 12 columns an agent broadcasts (follower; the leader's are x_T then x_0, same order).
BROADCAST_COLUMNS = tuple([f"phi_{q}[{c}]" for q in "pva" for c in "xy"]
                          + [f"{q}_hat[{c}]" for q in "pva" for c in "xy"])
GOOD, BAD = 0, 1


# ----------------------------------------------------------------------------- links

def ge_stationary_bad(p_gb: float, p_bg: float) -> float:
    """Stationary probability of the bad state of a Gilbert-Elliott chain, p_gb / (p_gb + p_bg)."""
    if p_gb + p_bg <= 0:
        raise ValueError("p_gb + p_bg must be > 0 (the chain would never move)")
    return p_gb / (p_gb + p_bg)


def ge_stationary_loss(p_gb: float, p_bg: float, loss_good: float, loss_bad: float) -> float:
    """Long-run loss rate of a Gilbert-Elliott link (closed form).

    ``(p_bg loss_good + p_gb loss_bad) / (p_gb + p_bg)``: the stationary law of the two-state
    chain, pi_bad = p_gb / (p_gb + p_bg), weighting the loss probability of each state.
    """
    pb = ge_stationary_bad(p_gb, p_bg)
    return (1.0 - pb) * loss_good + pb * loss_bad


def ge_rate_variance(p_gb: float, p_bg: float, loss_good: float, loss_bad: float) -> float:
    """Asymptotic variance per step of a stationary GE link's loss indicator, n Var(mean of n).

    The loss indicators are correlated through the chain: with r the stationary rate,
    pi_g, pi_b the stationary law and lam = 1 - p_gb - p_bg the chain's second eigenvalue,
    ``Cov(X_0, X_t) = (loss_bad - loss_good)^2 pi_g pi_b lam^t`` for t >= 1, so
    ``n Var(mean) -> r (1 - r) + 2 (loss_bad - loss_good)^2 pi_g pi_b lam / (1 - lam)``.
    The sampling error of a measured rate over n steps of L independent links is
    ``sqrt(ge_rate_variance / (n L))``.
    """
    pb = ge_stationary_bad(p_gb, p_bg)
    r = ge_stationary_loss(p_gb, p_bg, loss_good, loss_bad)
    lam = 1.0 - p_gb - p_bg
    return r * (1 - r) + 2.0 * (loss_bad - loss_good) ** 2 * pb * (1 - pb) * lam / (1 - lam)


def carry_link_state(old_recv, old_send, new_recv, new_send, values: np.ndarray,
                     fill) -> np.ndarray:
    """Per-link arrays across a graph rebuild: links present before keep their values.

    Parameters
    ----------
    old_recv, old_send : array_like
        (E_old,) endpoints of the old slots (:func:`link_endpoints`).
    new_recv, new_send : array_like
        (E_new,) endpoints of the new slots.
    values : numpy.ndarray
        (B, E_old, ...) per-link values (GE states, held values).
    fill : scalar or numpy.ndarray
        Value of new links; an array of shape (B, E_new, ...) gives one per new slot (e.g. the
        sender's current broadcast for held values, a stationary draw for GE states).

    Returns
    -------
    numpy.ndarray
        (B, E_new, ...).
    """
    old_key = np.asarray(old_recv, np.int64) * (2**31) + np.asarray(old_send, np.int64)
    new_key = np.asarray(new_recv, np.int64) * (2**31) + np.asarray(new_send, np.int64)
    order = np.argsort(old_key, kind="stable")
    found = np.zeros(len(new_key), bool)
    src = np.zeros(len(new_key), np.int64)
    if len(old_key):
        pos = np.minimum(np.searchsorted(old_key[order], new_key), len(old_key) - 1)
        found = old_key[order][pos] == new_key
        src = order[pos]
    shape = (values.shape[0], len(new_key)) + values.shape[2:]
    out = np.empty(shape, values.dtype)
    out[...] = fill
    out[:, found] = values[:, src[found]]
    return out


# ----------------------------------------------------------------------------- delay
def delay_steps(delay: float, dt: float) -> int:
    """tau / dt as a whole number of steps; ValueError if tau is not a multiple of dt."""
    ratio = delay / dt
    k = round(ratio)
    if abs(ratio - k) > max(1e-9, 64 * 2.0**-52 * abs(ratio)):
        raise ValueError(f"delay {delay:g} s is {ratio:.6f} steps of dt = {dt:g} s; it must be a "
                         f"whole number of steps, e.g. {k * dt:.12g}")
    return int(k)


def ring_lag(d: int, scheme: str) -> int:
    """How many steps before the current state ``src`` the delayed terms read.

    The undelayed explicit step reads the neighbours at step k (``src``); delayed by d it reads
    k - d: lag d. The undelayed implicit step solves for the neighbours at k + 1; delayed by d
    it reads k + 1 - d, which is known for d >= 1: lag d - 1 (d = 1 reads ``src`` itself).
    """
    if scheme == "explicit":
        return d
    if scheme == "implicit":
        return max(d - 1, 0)
    raise ValueError(f"scheme must be 'explicit' or 'implicit', got {scheme!r}")


def ring_depth(lag: int) -> int:
    """Slots L of the per-agent history ring: lag + 1 (0: no ring, read ``src``).

    At step k every agent writes its broadcast of step k to slot ``k mod L`` and receivers read
    step k - lag from slot ``(k + 1) mod L``: for lag >= 1 the two slots differ, so one parallel
    pass may write and read the ring in any order without a race.
    """
    return lag + 1 if lag > 0 else 0


def ring_write_slot(k: int, depth: int) -> int:
    """Slot written at step k (:func:`ring_depth`)."""
    return k % depth


def ring_read_slot(k: int, depth: int) -> int:
    """Slot read at step k, holding step k - (depth - 1), or step 0 while k < depth - 1."""
    return (k + 1) % depth



# ----------------------------------------------------------------------------- dropout
@dataclass(frozen=True, order=True)
class DropoutEvent:
    """Follower ``follower`` (1..M) stops communicating at ``t`` (s)."""

    t: float
    follower: int


def dropout_schedule(events, n_followers: int) -> list[DropoutEvent]:
    """An explicit dropout list, checked and sorted by time.

    Parameters
    ----------
    events : iterable of mapping or (follower, t)
        ``{follower: i, t: t_i}`` entries, i in 1..M, t_i >= 0 s.
    n_followers : int
        M.

    Returns
    -------
    list of DropoutEvent
        Sorted by (t, follower). ValueError names the entry that is wrong.
    """
    out, seen = [], set()
    for n, ev in enumerate(events):
        f, t = (ev["follower"], ev["t"]) if isinstance(ev, dict) else ev
        if not 1 <= int(f) <= n_followers:
            raise ValueError(f"[{n}].follower: follower {f} does not exist (followers are "
                             f"1..{n_followers})")
        if not (math.isfinite(t) and t >= 0):
            raise ValueError(f"[{n}].t: must be a finite time >= 0 s, got {t}")
        if int(f) in seen:
            raise ValueError(f"[{n}].follower: follower {f} drops out twice; give each once")
        seen.add(int(f))
        out.append(DropoutEvent(float(t), int(f)))
    return sorted(out)


def random_dropout(rate: float, seed: int, n_followers: int, t_final: float,
                   member: int = 0) -> list[DropoutEvent]:
    """Random failures: each follower fails at an exponential time of rate lambda (1/s).

    Follower i's failure time is ``-ln(u_i) / rate`` with u_i uniform 0 of channel
    ``CH_DROPOUT`` at (seed, member, step 0, receiver i, sender 0): independent, memoryless,
    expected count ``M (1 - exp(-rate t_final))`` by ``t_final``. Returns the failures at
    ``t <= t_final``, sorted.
    """
    f = np.arange(1, n_followers + 1, dtype=np.int64)
    u = uniform_pair(seed, member, 0, f, 0, CH_DROPOUT)[..., 0]
    t = -np.log(u) / rate if rate > 0 else np.full(n_followers, np.inf)
    keep = t <= t_final
    return sorted(DropoutEvent(float(ti_), int(fi)) for ti_, fi in zip(t[keep], f[keep]))


def dropout_step(t: float, dt: float) -> int:
    """First step k with k dt >= t (up to float rounding): the follower is silent from step k."""
    return int(math.ceil(t / dt - 1e-9))


@dataclass
class GraphCheck:
    """What is left of Assumption 2.1 once some followers are gone.

    Attributes
    ----------
    remaining : list of int
        Followers still communicating, 1..M.
    connected : bool
        The remaining follower graph is connected (no remaining follower: True).
    components : list of list of int
        Its connected components, largest first.
    cut_off : list of int
        Remaining followers in a component with no pinned follower: no path to the leader, so
        their observers lose the reference (H singular on that block).
    lambda_min_h : float
        Smallest eigenvalue of H = L + diag(a_i0) on the remaining followers (0 when some are cut
        off; Assumption 2.1 holds iff connected and > 0).
    """

    remaining: list[int]
    connected: bool
    components: list[list[int]]
    cut_off: list[int]
    lambda_min_h: float = field(default=float("nan"))

    @property
    def assumption_2_1(self) -> bool:
        """Connected and pinned: H positive definite."""
        return self.connected and not self.cut_off and bool(self.remaining)


def check_graph(n_followers: int, edges, pinned, dropped=(), eig_limit: int = 2000) -> GraphCheck:
    """Connectivity and pinning of the follower graph after removing ``dropped``.

    Parameters
    ----------
    n_followers : int
        M.
    edges : array_like
        (E, 2) undirected follower edges, numbers 1..M.
    pinned : array_like
        Followers with a_i0 > 0 (numbers 1..M), or an (M,) array of a_i0.
    dropped : iterable of int
        Followers removed (numbers 1..M).
    eig_limit : int
        Largest remaining count for which lambda_min(H) is computed densely; above it, scipy's
        shift-invert eigsh.

    Returns
    -------
    GraphCheck
    """
    m = n_followers
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    a0 = np.asarray(pinned, dtype=np.float64)
    if a0.shape != (m,):
        mask = np.zeros(m)
        mask[np.asarray(pinned, dtype=np.int64).reshape(-1) - 1] = 1.0
        a0 = mask
    alive = np.ones(m, bool)
    alive[np.asarray(list(dropped), dtype=np.int64).reshape(-1) - 1] = False
    keep = np.flatnonzero(alive)
    new_id = -np.ones(m, np.int64)
    new_id[keep] = np.arange(len(keep))
    if len(e):
        ok = alive[e[:, 0] - 1] & alive[e[:, 1] - 1] & (e[:, 0] != e[:, 1])
        e = e[ok]
    r = len(keep)
    if r == 0:
        return GraphCheck([], True, [], [], float("nan"))
    i, j = new_id[e[:, 0] - 1], new_id[e[:, 1] - 1]
    adj = sp.coo_matrix((np.ones(2 * len(i)), (np.r_[i, j], np.r_[j, i])), shape=(r, r)).tocsr()
    adj.data[:] = 1.0  # duplicate edges count once
    n_comp, label = connected_components(adj, directed=False)
    comps = [sorted((keep[label == c] + 1).tolist()) for c in range(n_comp)]
    comps.sort(key=lambda c: (-len(c), c[0]))
    pins = a0[keep] > 0
    pinned_comp = np.zeros(n_comp, bool)
    pinned_comp[np.unique(label[pins])] = True
    cut = sorted((keep[~pinned_comp[label]] + 1).tolist())
    deg = np.asarray(adj.sum(axis=1)).ravel()
    h = sp.diags(deg + a0[keep]) - adj
    if cut:
        lam = 0.0
    elif r <= eig_limit:
        lam = float(np.linalg.eigvalsh(h.toarray())[0])
    else:
        from scipy.sparse.linalg import eigsh

        from ...topology.matrix import arpack_start_vector  # the same H, the same bits in any process
        lam = float(eigsh(h.tocsc(), k=1, sigma=0, which="LM", return_eigenvectors=False,
                          v0=arpack_start_vector(r))[0])
    return GraphCheck((keep + 1).tolist(), n_comp == 1, comps, cut, lam)


# ----------------------------------------------------------------------------- switching
def proximity_edges(positions: np.ndarray, radius: float) -> np.ndarray:
    """Edges between followers closer than ``radius`` (the proximity switching rule).

    Parameters
    ----------
    positions : numpy.ndarray
        (M, 2) follower positions p_i, m.
    radius : float
        R_c, m; a pair at distance exactly R_c is not linked.

    Returns
    -------
    numpy.ndarray
        (E, 2) int64 follower numbers 1..M, i < j, sorted.
    """
    from scipy.spatial import cKDTree

    pos = np.asarray(positions, dtype=np.float64)
    pairs = cKDTree(pos).query_pairs(np.nextafter(radius, 0.0), output_type="ndarray")
    pairs = np.sort(pairs.astype(np.int64), axis=1) + 1
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else pairs.reshape(0, 2)


def schedule_index(k: int, dt: float, dwell: float, n_graphs: int) -> int:
    """Which graph of a ``switching: schedule`` cycle is active at step k: floor(k dt / T_d) mod n."""
    return int(math.floor(k * dt / dwell + 1e-9)) % n_graphs
