"""Follower graph families: the kinds, their parameters, the edge lists, connectivity.

Followers are numbered 1..M as in the paper. The graph is built from edge arrays (NumPy, SciPy) so
that a ring or a random geometric graph of 100,000 followers takes about a second; the
:class:`networkx.Graph` view is built only on request.

This module takes plain values (kind, count, params) and knows nothing of the configuration types,
so :mod:`ti_encircle.config` can call it while validating. :func:`resolve_params` gives the
parameters a graph is built with (defaults filled in, a grid's missing side solved) without
touching what the user wrote; :func:`cached_edges` builds a graph once per distinct input, so the
validation's connectivity check and :func:`~ti_encircle.topology.build_topology` share one build.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Mapping
from typing import Any

import networkx as nx
import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph

from ..errors import ConfigError

__all__ = [
    "KINDS",
    "RANDOM_KINDS",
    "GRAPH_CACHE_BYTES",
    "GRAPH_CACHE_ENTRIES",
    "square_factors",
    "default_params",
    "resolve_params",
    "normalise_edges",
    "build_edges",
    "graph_key",
    "cached_edges",
    "clear_graph_cache",
    "build_graph",
    "graph_from_edges",
    "adjacency_matrix",
    "connectivity_error",
    "disconnected_message",
]

KINDS = ("ring", "path", "star", "complete", "grid", "erdos_renyi", "watts_strogatz",
         "barabasi_albert", "random_geometric", "edges")
RANDOM_KINDS = ("erdos_renyi", "watts_strogatz", "barabasi_albert", "random_geometric")
#: Bytes of edge and position arrays above which :func:`cached_edges` drops older graphs.
GRAPH_CACHE_BYTES = 512 * 2**20
#: Most graphs that :func:`cached_edges` keeps (the least recently used goes first; the latest
#: is always kept).
GRAPH_CACHE_ENTRIES = 32


def square_factors(n: int) -> tuple[int, int]:
    """Most square rows x cols = n with rows <= cols.

    Parameters
    ----------
    n : int
        >= 1.

    Returns
    -------
    tuple of int
        (rows, cols).
    """
    rows = int(math.isqrt(n))
    while n % rows:
        rows -= 1
    return rows, n // rows


def default_params(kind: str, n_followers: int) -> dict[str, Any]:
    """Default generator parameters of a topology kind for M followers.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    n_followers : int
        M.

    Returns
    -------
    dict
        grid: rows, cols (most square factorisation); erdos_renyi: p = min(1, 2 ln M / M), seed;
        watts_strogatz: k = 4 clipped to an even number < M, p = 0.1, seed; barabasi_albert:
        m = min(2, M - 1), seed; random_geometric: radius = 1.5 sqrt(2 ln M / (pi M)) clipped to
        <= 1.5, seed; other kinds: {}.
    """
    m = int(n_followers)
    if kind == "grid":
        rows, cols = square_factors(max(m, 1))
        return {"rows": rows, "cols": cols}
    if kind == "erdos_renyi":
        return {"p": min(1.0, 2.0 * math.log(m) / m) if m > 1 else 1.0, "seed": 0}
    if kind == "watts_strogatz":
        k = min(4, m - 1)
        return {"k": max(2, k - k % 2), "p": 0.1, "seed": 0}
    if kind == "barabasi_albert":
        return {"m": max(1, min(2, m - 1)), "seed": 0}
    if kind == "random_geometric":
        rad = 1.5 * math.sqrt(2.0 * math.log(m) / (math.pi * m)) if m > 1 else 1.5
        return {"radius": min(1.5, rad), "seed": 0}
    return {}


def resolve_params(kind: str, n_followers: int,
                   params: Mapping[str, Any] | None = None) -> tuple[dict[str, Any], list[str]]:
    """The generator parameters a graph is built with, and what is wrong with them.

    The given values win over :func:`default_params`; a grid with only ``rows`` or ``cols`` gets
    the other side from M. Nothing passed in is modified.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    n_followers : int
        M.
    params : mapping, optional
        Type-checked parameters as given (None values count as not given).

    Returns
    -------
    params : dict
        Resolved parameters: the defaults' keys first, then the given ones.
    errors : list of str
        ``"topology.params...: message"`` strings; empty when the parameters fit M.
    """
    m = int(n_followers)
    p = {k: v for k, v in dict(params or {}).items() if v is not None}
    errs: list[str] = []
    if kind == "grid":
        r, c = p.get("rows"), p.get("cols")
        if r is None and c is None:
            r, c = square_factors(m)
        elif r is None or c is None:
            known = r or c
            if m % known:
                errs.append(f"topology.params: grid with {'rows' if r else 'cols'} = {known} "
                            f"does not divide followers.count = {m}")
            r, c = (r, m // known) if r else (m // known, c)
        elif r * c != m:
            errs.append(f"topology.params: grid rows*cols = {r}*{c} = {r * c} must equal "
                        f"followers.count = {m}")
        p.update(rows=r, cols=c)
    p = {**default_params(kind, m), **p}
    if kind == "watts_strogatz" and not (p["k"] % 2 == 0 and 2 <= p["k"] < m):
        errs.append(f"topology.params.k: watts_strogatz needs an even k with 2 <= k < M = {m}, "
                    f"got {p['k']}")
    if kind == "barabasi_albert" and not 1 <= p["m"] < m:
        errs.append(f"topology.params.m: barabasi_albert needs 1 <= m < M = {m}, got {p['m']}")
    return p, errs


def normalise_edges(edges, n: int | None = None) -> np.ndarray:
    """(E, 2) int64 follower numbers, i < j, no self loops or duplicates, sorted.

    Parameters
    ----------
    edges : array_like
        (E, 2) follower numbers.
    n : int, optional
        M: numbers outside 1..M raise :class:`~ti_encircle.errors.ConfigError`.

    Returns
    -------
    numpy.ndarray
    """
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if n is not None and e.size and (e.min() < 1 or e.max() > n):
        raise ConfigError([f"topology.edges: follower numbers must be in 1..{n}"])
    e = np.sort(e, axis=1)
    e = e[e[:, 0] != e[:, 1]]
    if not e.size:
        return e.reshape(0, 2)
    base = int(e.max()) + 1
    code = np.sort(e[:, 0] * base + e[:, 1])  # (i, j) pairs in lexicographic order
    code = code[np.concatenate([[True], code[1:] != code[:-1]])]
    return np.column_stack([code // base, code % base])


def _nx_edges(g: nx.Graph, offset: int = 1) -> np.ndarray:
    return np.array(list(g.edges()), dtype=np.int64).reshape(-1, 2) + offset


def _locality_order(pos: np.ndarray, radius: float) -> np.ndarray:
    """The points re-numbered cell row by cell row (serpentine), cells of side ``radius``.

    A relabelling of the same random graph, so that neighbours get nearby follower numbers: the
    kernels' neighbour gathers then hit memory that is already in cache (measured: the random
    numbering made a 10^5-follower random geometric graph several times slower per step).
    """
    n_cells = max(1, int(math.ceil(1.0 / max(radius, 1e-12))))
    cell = np.minimum((pos / max(radius, 1e-12)).astype(np.int64), n_cells - 1)
    row, col = cell[:, 1], cell[:, 0]
    col = np.where(row % 2 == 0, col, n_cells - 1 - col)
    return pos[np.lexsort((pos[:, 0], col, row))]


def build_edges(kind: str, n_followers: int, params: Mapping[str, Any] | None = None,
                edges=None) -> tuple[np.ndarray, np.ndarray | None]:
    """Edge list of the follower graph (a_ij = 1 on each edge, undirected).

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`. ring: 1-2-...-M-1; path: 1-2-...-M; star: centre 1; complete;
        grid: rows x cols lattice, follower ``r*cols + c + 1`` at row r, column c; erdos_renyi,
        watts_strogatz, barabasi_albert: the networkx generators (nodes 0..M-1 shifted to 1..M);
        random_geometric: M points uniform in the unit square (``numpy.random.default_rng(seed)``),
        numbered along rows of cells of side ``radius`` (see :func:`_locality_order`) and joined
        when their distance is <= radius (``scipy.spatial.cKDTree``); edges: ``edges``.
    n_followers : int
        M >= 1.
    params : mapping, optional
        Generator parameters; missing ones take :func:`default_params`.
    edges : array_like, optional
        (E, 2) follower numbers, for kind ``"edges"`` only.

    Returns
    -------
    edges : numpy.ndarray
        (E, 2) int64 follower numbers with i < j, sorted, no duplicates or self loops.
    positions : numpy.ndarray or None
        (M, 2) node positions in the unit square for random_geometric, else None.
    """
    m = int(n_followers)
    if kind not in KINDS:
        raise ConfigError([f"topology.kind: unknown topology kind {kind!r} (valid kinds: "
                           f"{', '.join(KINDS)})"])
    p = {**default_params(kind, m), **dict(params or {})}
    ids = np.arange(1, m + 1, dtype=np.int64)
    pos = None
    if kind == "ring":
        e = np.column_stack([ids, np.roll(ids, -1)]) if m > 2 else np.column_stack([ids[:-1], ids[1:]])
    elif kind == "path":
        e = np.column_stack([ids[:-1], ids[1:]])
    elif kind == "star":
        e = np.column_stack([np.ones(m - 1, dtype=np.int64), ids[1:]])
    elif kind == "complete":
        i, j = np.triu_indices(m, k=1)
        e = np.column_stack([i, j]) + 1
    elif kind == "grid":
        rows, cols = int(p["rows"]), int(p["cols"])
        if rows * cols != m:
            raise ConfigError([f"topology.params: grid rows*cols = {rows}*{cols} = {rows * cols} "
                               f"must equal followers.count = {m}"])
        idx = np.arange(m, dtype=np.int64).reshape(rows, cols) + 1
        e = np.concatenate([np.column_stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()]),
                            np.column_stack([idx[:-1, :].ravel(), idx[1:, :].ravel()])])
    elif kind == "erdos_renyi":
        e = _nx_edges(nx.fast_gnp_random_graph(m, float(p["p"]), seed=int(p["seed"])))
    elif kind == "watts_strogatz":
        e = _nx_edges(nx.watts_strogatz_graph(m, int(p["k"]), float(p["p"]), seed=int(p["seed"])))
    elif kind == "barabasi_albert":
        e = _nx_edges(nx.barabasi_albert_graph(m, int(p["m"]), seed=int(p["seed"])))
    elif kind == "random_geometric":
        from scipy.spatial import cKDTree

        pos = _locality_order(np.random.default_rng(int(p["seed"])).random((m, 2)), float(p["radius"]))
        e = cKDTree(pos).query_pairs(float(p["radius"]), output_type="ndarray").astype(np.int64) + 1
    else:  # "edges"
        if edges is None:
            raise ConfigError(["topology.edges: required for topology kind 'edges'; give a list of "
                               "[i, j] follower pairs"])
        e = edges
    return normalise_edges(e, m), pos


_CACHE: OrderedDict[tuple, tuple[np.ndarray, np.ndarray | None]] = OrderedDict()
_CACHE_LOCK = threading.Lock()


def graph_key(kind: str, n_followers: int, params: Mapping[str, Any] | None = None,
              edges=None) -> tuple | None:
    """The inputs of :func:`build_edges` as a hashable key; None where one is not hashable.

    Parameters
    ----------
    kind, n_followers, params, edges
        As :func:`build_edges`.

    Returns
    -------
    tuple or None
    """
    p = tuple(sorted((str(k), v) for k, v in dict(params or {}).items()))
    e = None if edges is None else tuple(map(tuple, np.asarray(edges).tolist()))
    key = (str(kind), int(n_followers), p, e)
    try:
        hash(key)
    except TypeError:
        return None
    return key


def cached_edges(kind: str, n_followers: int, params: Mapping[str, Any] | None = None,
                 edges=None) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`build_edges`, built once per distinct input and kept for the next caller.

    The configuration's connectivity check (Assumption 2.1) and
    :func:`~ti_encircle.topology.build_topology` call this with the same resolved parameters, so
    a graph of 100,000 followers is built once. The arrays returned are shared and read-only. The
    cache drops the least recently used graphs while it holds more than
    :data:`GRAPH_CACHE_ENTRIES` graphs or :data:`GRAPH_CACHE_BYTES` bytes, but always keeps the
    latest one (however large: a run's graph is built once).

    Parameters
    ----------
    kind, n_followers, params, edges
        As :func:`build_edges`.

    Returns
    -------
    edges : numpy.ndarray
        (E, 2) int64, read-only.
    positions : numpy.ndarray or None
        (M, 2), read-only, or None.
    """
    key = graph_key(kind, n_followers, params, edges)
    if key is not None:
        with _CACHE_LOCK:
            hit = _CACHE.get(key)
            if hit is not None:
                _CACHE.move_to_end(key)
                return hit
    built = build_edges(kind, n_followers, params, edges)
    for a in built:
        if a is not None:
            a.setflags(write=False)
    if key is not None:
        with _CACHE_LOCK:
            _CACHE[key] = built
            while len(_CACHE) > 1 and (len(_CACHE) > GRAPH_CACHE_ENTRIES
                                       or _cached_bytes() > GRAPH_CACHE_BYTES):
                _CACHE.popitem(last=False)
    return built


def _cached_bytes() -> int:
    return sum(a.nbytes for built in _CACHE.values() for a in built if a is not None)


def clear_graph_cache() -> None:
    """Forget every graph :func:`cached_edges` keeps."""
    with _CACHE_LOCK:
        _CACHE.clear()


def build_graph(kind: str, n_followers: int, params: Mapping[str, Any] | None = None,
                edges=None) -> nx.Graph:
    """The follower graph as a :class:`networkx.Graph` with nodes 1..M (see :func:`build_edges`).

    Parameters
    ----------
    kind, n_followers, params, edges
        As :func:`build_edges`.

    Returns
    -------
    networkx.Graph
    """
    e, _ = build_edges(kind, n_followers, params, edges)
    return graph_from_edges(int(n_followers), e)


def graph_from_edges(m: int, e: np.ndarray) -> nx.Graph:
    """A :class:`networkx.Graph` with nodes 1..M and the (E, 2) edges ``e``."""
    g = nx.Graph()
    g.add_nodes_from(range(1, m + 1))
    g.add_edges_from(e.tolist())
    return g


def adjacency_matrix(m: int, e: np.ndarray) -> sp.csr_matrix:
    """Symmetric 0/1 adjacency (M, M), CSR with sorted indices."""
    rows = np.concatenate([e[:, 0], e[:, 1]]) - 1
    cols = np.concatenate([e[:, 1], e[:, 0]]) - 1
    a = sp.csr_matrix((np.ones(rows.size), (rows, cols)), shape=(m, m))
    a.sort_indices()
    return a


def connectivity_error(n_followers: int, edges, kind: str = "edges",
                       params: Mapping[str, Any] | None = None) -> str | None:
    """Assumption 2.1 (first half): the message if the follower graph is not connected, else None.

    Parameters
    ----------
    n_followers : int
        M.
    edges : array_like
        (E, 2) follower numbers.
    kind : str
        Topology kind, used to suggest a fix.
    params : mapping, optional
        Resolved generator parameters, quoted in the suggestion for random kinds.

    Returns
    -------
    str or None
        e.g. ``"topology: follower graph is not connected (3 components: {1,2}, {3}, {4}); ..."``.
    """
    m = int(n_followers)
    return disconnected_message(m, adjacency_matrix(m, normalise_edges(edges, m)), kind, params)


def disconnected_message(m: int, adj: sp.csr_matrix, kind: str, params) -> str | None:
    """The message of :func:`connectivity_error` for an (M, M) adjacency ``adj``, or None."""
    n_comp, labels = csgraph.connected_components(adj, directed=False)
    if n_comp == 1:
        return None
    order = np.argsort(labels, kind="stable")
    groups = np.split(order + 1, np.cumsum(np.bincount(labels))[:-1])
    shown = ", ".join("{" + ",".join(map(str, g[:8])) + (",..." if len(g) > 8 else "") + "}"
                      for g in groups[:6])
    more = f", ... ({n_comp - 6} more)" if n_comp > 6 else ""
    msg = (f"topology: follower graph is not connected ({n_comp} components: {shown}{more}); "
           "Assumption 2.1 needs a connected graph")
    p = {**default_params(kind, m), **dict(params or {})}
    hint = {"erdos_renyi": f"a larger p (now {p.get('p')})",
            "random_geometric": f"a larger radius (now {p.get('radius')})",
            "watts_strogatz": f"a smaller p or larger k (now p={p.get('p')}, k={p.get('k')})"}
    if kind in hint:
        msg += f"; use {hint[kind]} or another seed (now {p.get('seed')})"
    elif kind == "edges":
        msg += "; add edges that join the components"
    return msg
