"""Follower communication graph, pinning to the leader and the matrix H = L + diag(a_i0).

Followers are numbered 1..M as in the paper; arrays indexed by follower use 0-based index q = i - 1.
The graph is built from edge arrays (NumPy, SciPy) so that a ring or a random geometric graph of
100,000 followers takes about a second; the :class:`networkx.Graph` view is built lazily.

This module takes plain values (kind, count, params, pinning rule) and imports the configuration
types only for type checking, so :mod:`ti_encircle.config` can call it while validating.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import networkx as nx
import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as sla

from .errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from .config import ScenarioConfig

__all__ = [
    "KINDS",
    "RANDOM_KINDS",
    "Topology",
    "default_params",
    "build_edges",
    "build_graph",
    "connectivity_error",
    "check_pinned",
    "resolve_pinned",
    "topology_from_edges",
    "build_topology",
]

KINDS = ("ring", "path", "star", "complete", "grid", "erdos_renyi", "watts_strogatz",
         "barabasi_albert", "random_geometric", "edges")
RANDOM_KINDS = ("erdos_renyi", "watts_strogatz", "barabasi_albert", "random_geometric")
DENSE_EIG_MAX = 2000  # dense eigvalsh up to this many followers, sparse eigsh above
DIAMETER_MAX = 5000  # diameter is computed (BFS from every node) up to this many followers


def _square_factors(n: int) -> tuple[int, int]:
    """Most square rows x cols = n with rows <= cols."""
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
        rows, cols = _square_factors(max(m, 1))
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


def _normalise_edges(edges, n: int | None = None) -> np.ndarray:
    """(E, 2) int64 follower numbers, i < j, no self loops or duplicates, sorted."""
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
    return _normalise_edges(e, m), pos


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
    return _graph_from_edges(int(n_followers), e)


def _graph_from_edges(m: int, e: np.ndarray) -> nx.Graph:
    g = nx.Graph()
    g.add_nodes_from(range(1, m + 1))
    g.add_edges_from(e.tolist())
    return g


def _adjacency(m: int, e: np.ndarray) -> sp.csr_matrix:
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
    return _disconnected_message(m, _adjacency(m, _normalise_edges(edges, m)), kind, params)


def _disconnected_message(m: int, adj: sp.csr_matrix, kind: str, params) -> str | None:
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


def _rule_items(rule, m: int) -> list[int] | dict[str, int]:
    """The rule as follower numbers or ``{name: k}``, a count ``sqrt`` made round(sqrt(M))."""
    if hasattr(rule, "model_dump"):
        rule = rule.model_dump()
    if isinstance(rule, Mapping):
        return {k: (max(1, int(round(math.sqrt(m)))) if v == "sqrt" else v)
                for k, v in rule.items() if v is not None}
    if isinstance(rule, (int, np.integer)):
        return [int(rule)]
    return [int(x) for x in rule]


def check_pinned(rule, n_followers: int) -> list[str]:
    """Problems of a pinning rule for M followers, as "topology.pinned...: message" strings.

    Parameters
    ----------
    rule : list of int or mapping
        Follower numbers, or one of ``{first: k}``, ``{evenly_spaced: k}``, ``{highest_degree: k}``
        (k a count, or ``"sqrt"`` for round(sqrt(M))).
    n_followers : int
        M.

    Returns
    -------
    list of str
        Empty when the rule is valid and pins at least one follower (Assumption 2.1).
    """
    m = int(n_followers)
    items = _rule_items(rule, m)
    none = ("topology.pinned: no follower is pinned; Assumption 2.1 needs at least one follower "
            "that hears the leader (e.g. pinned: [1])")
    if isinstance(items, dict):
        if len(items) != 1:
            return ["topology.pinned: give exactly one of first, evenly_spaced, highest_degree"]
        (name, k), = items.items()
        if k < 1:
            return [none]
        if k > m:
            return [f"topology.pinned.{name}: {k} followers asked for but there are only {m}"]
        return []
    errs = [f"topology.pinned[{n}]: follower {i} does not exist ({m} followers)"
            for n, i in enumerate(items) if not 1 <= i <= m]
    seen: set[int] = set()
    for n, i in enumerate(items):
        if i in seen:
            errs.append(f"topology.pinned[{n}]: follower {i} is listed twice")
        seen.add(i)
    return errs or ([] if items else [none])


def resolve_pinned(rule, graph: nx.Graph | None = None, *, n_followers: int | None = None,
                   degree=None) -> np.ndarray:
    """Follower numbers that hear the leader (a_i0 = 1).

    Parameters
    ----------
    rule : list of int or mapping
        Explicit numbers, ``{first: k}`` (1..k), ``{evenly_spaced: k}`` (``1 + floor(j*M/k)``,
        j = 0..k-1) or ``{highest_degree: k}`` (the k largest degrees, ties to the lower number);
        k may be ``"sqrt"``: round(sqrt(M)).
    graph : networkx.Graph, optional
        Follower graph (nodes 1..M); gives M and the degrees.
    n_followers : int, optional
        M, when no graph is given.
    degree : array_like, optional
        (M,) degrees, when no graph is given (needed for highest_degree).

    Returns
    -------
    numpy.ndarray
        Sorted int64 follower numbers.

    Raises
    ------
    ConfigError
        If the rule is invalid or pins nobody (Assumption 2.1).
    """
    if graph is not None:
        n_followers = graph.number_of_nodes()
        degree = np.array([graph.degree(i) for i in range(1, n_followers + 1)])
    m = int(n_followers)
    errs = check_pinned(rule, m)
    if errs:
        raise ConfigError(errs)
    items = _rule_items(rule, m)
    if not isinstance(items, dict):
        return np.unique(np.asarray(items, dtype=np.int64))
    (name, k), = items.items()
    if name == "first":
        out = np.arange(1, k + 1)
    elif name == "evenly_spaced":
        out = 1 + (np.arange(k) * m) // k
    elif name == "highest_degree":
        if degree is None:
            raise ValueError("highest_degree pinning needs the graph or its degrees")
        out = np.argsort(-np.asarray(degree), kind="stable")[:k] + 1
    else:
        raise ConfigError([f"topology.pinned: unknown rule {name!r}"])
    return np.sort(out.astype(np.int64))


_ARPACK_STAGES = ((1e-10, 50), (1e-4, 500))


def _arpack_extreme(op, which: str, stages=_ARPACK_STAGES) -> float:
    """Extreme eigenvalue of a symmetric operator by ARPACK, loosening the tolerance in stages.

    An isolated extreme eigenvalue converges at the first stage (tol 1e-10). One inside a dense
    cluster (large regular graphs with many pinned followers) only meets a looser residual test;
    its Ritz value is then still within about the tolerance (relative) of the true one (about 1e-5 for a pinned-everywhere ring of 100,000).
    """
    for n, (tol, maxiter) in enumerate(stages):
        try:
            return float(sla.eigsh(op, k=1, which=which, return_eigenvectors=False, tol=tol,
                                   maxiter=maxiter)[0])
        except sla.ArpackNoConvergence:
            if n == len(stages) - 1:
                raise
    raise AssertionError("unreachable")


@dataclass
class Topology:
    """Follower graph, pinning and H = L + diag(a_i0) (Lemma 2.1, docs/model.md notation).

    Attributes
    ----------
    n_followers : int
        M.
    kind : str
        Topology kind.
    edges : numpy.ndarray
        (E, 2) int64 follower numbers, i < j.
    pinned : numpy.ndarray
        Sorted int64 numbers (1..M) of the followers that hear the leader.
    a0 : numpy.ndarray
        (M,) float64, a_i0 (1.0 where pinned).
    indptr : numpy.ndarray
        (M+1,) int32 CSR row pointers of the adjacency a_ij (symmetric, no self loops).
    indices : numpy.ndarray
        (nnz,) int32 0-based neighbour indices, sorted within each row; nnz = 2 E.
    degree : numpy.ndarray
        (M,) int32.
    n_edges, max_degree : int
    max_row_abs_sum : float
        max_i (2 deg_i + a_i0), the Gershgorin bound of H's spectrum (largest absolute row sum).
    params : dict
        Resolved generator parameters.
    positions : numpy.ndarray or None
        (M, 2) node positions (random_geometric only).
    """

    n_followers: int
    kind: str
    edges: np.ndarray
    pinned: np.ndarray
    a0: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    degree: np.ndarray
    n_edges: int
    max_degree: int
    max_row_abs_sum: float
    params: dict = field(default_factory=dict)
    positions: np.ndarray | None = None

    @cached_property
    def graph(self) -> nx.Graph:
        """The follower graph, nodes 1..M (built on first access)."""
        return _graph_from_edges(self.n_followers, self.edges)

    @cached_property
    def adjacency(self) -> sp.csr_matrix:
        """(M, M) CSR adjacency a_ij, float64."""
        data = np.ones(self.indices.size)
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n_followers,) * 2)

    @cached_property
    def H(self) -> sp.csr_matrix:
        """H = L + diag(a_i0), (M, M) CSR float64 (Lemma 2.1; the "B" there is diag(a_i0))."""
        h = sp.diags(self.degree.astype(np.float64) + self.a0) - self.adjacency
        return sp.csr_matrix(h)

    @cached_property
    def _dense_eigs(self) -> np.ndarray:
        return np.linalg.eigvalsh(self.H.toarray())

    @cached_property
    def lambda_min_h(self) -> float:
        """Smallest eigenvalue of H, > 0 under Assumption 2.1 (Lemma 2.1); used by (11), (17).

        Dense ``eigvalsh`` for M <= 2000, else shift-invert ``eigsh`` about 0 with a sparse LU
        (minimum-degree ordering), relative accuracy ~1e-10 for an isolated eigenvalue (the usual
        case: few pinned followers) and ~1e-4 at worst inside a dense cluster; 0.0 if H is singular.
        """
        if self.n_followers <= DENSE_EIG_MAX:
            return float(self._dense_eigs[0])
        h = self.H.tocsc()
        try:
            lu = sla.splu(h, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                          options={"SymmetricMode": True})
        except RuntimeError:  # exactly singular: an unpinned component
            return 0.0
        op = sla.LinearOperator(h.shape, matvec=lu.solve, dtype=np.float64)
        return float(1.0 / _arpack_extreme(op, "LA"))

    @cached_property
    def lambda_max_h(self) -> float:
        """Largest eigenvalue of H.

        Dense for M <= 2000; else Lanczos ``eigsh``, and where that does not converge (a cluster
        at the top, e.g. a long path) shift-invert about the Gershgorin bound ``max_row_abs_sum``.
        """
        if self.n_followers <= DENSE_EIG_MAX:
            return float(self._dense_eigs[-1])
        try:
            return float(_arpack_extreme(self.H, "LA", stages=((1e-10, 100),)))
        except sla.ArpackNoConvergence:
            pass
        sigma = self.max_row_abs_sum  # >= lambda_max (Gershgorin), so H - sigma I <= 0
        h = (self.H - sigma * sp.identity(self.n_followers, format="csr")).tocsc()
        try:
            lu = sla.splu(h, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                          options={"SymmetricMode": True})
        except RuntimeError:  # singular: sigma itself is the largest eigenvalue
            return float(sigma)
        op = sla.LinearOperator(h.shape, matvec=lu.solve, dtype=np.float64)
        return float(sigma + 1.0 / _arpack_extreme(op, "SA"))

    @cached_property
    def diameter(self) -> int | None:
        """Graph diameter in hops; None if M > 5000 (too costly) or the graph is disconnected."""
        m = self.n_followers
        if m > DIAMETER_MAX:
            return None
        if m == 1:
            return 0
        best = 0
        for start in range(0, m, 256):
            d = csgraph.shortest_path(self.adjacency, unweighted=True, directed=False,
                                      indices=np.arange(start, min(m, start + 256)))
            if not np.all(np.isfinite(d)):
                return None
            best = max(best, int(d.max()))
        return best


def topology_from_edges(n_followers: int, edges, pinned, kind: str = "edges",
                        params: Mapping[str, Any] | None = None,
                        positions: np.ndarray | None = None) -> Topology:
    """A :class:`Topology` from an edge list and a pinning rule.

    Parameters
    ----------
    n_followers : int
        M.
    edges : array_like
        (E, 2) follower numbers 1..M.
    pinned : list of int or mapping
        Pinning rule, see :func:`resolve_pinned`.
    kind : str
        Recorded kind.
    params : mapping, optional
        Recorded generator parameters.
    positions : numpy.ndarray, optional
        (M, 2) node positions.

    Returns
    -------
    Topology

    Raises
    ------
    ConfigError
        Disconnected graph or no follower pinned (Assumption 2.1), bad follower numbers.
    """
    m = int(n_followers)
    e = _normalise_edges(edges, m)
    adj = _adjacency(m, e)
    msg = _disconnected_message(m, adj, kind, params)
    if msg:
        raise ConfigError([msg])
    degree = np.diff(adj.indptr).astype(np.int32)
    pins = resolve_pinned(pinned, n_followers=m, degree=degree)
    a0 = np.zeros(m)
    a0[pins - 1] = 1.0
    return Topology(
        n_followers=m, kind=kind, edges=e, pinned=pins, a0=a0,
        indptr=adj.indptr.astype(np.int32), indices=adj.indices.astype(np.int32), degree=degree,
        n_edges=int(e.shape[0]), max_degree=int(degree.max(initial=0)),
        max_row_abs_sum=float(np.max(2.0 * degree + a0)), params=dict(params or {}),
        positions=positions,
    )


def build_topology(cfg: ScenarioConfig) -> Topology:
    """The :class:`Topology` of a validated configuration.

    Reuses the edge list that validation built (so a graph of 100,000 followers is built once).

    Parameters
    ----------
    cfg : ScenarioConfig

    Returns
    -------
    Topology
    """
    top = cfg.topology
    m = cfg.followers.count
    cached = getattr(top, "_built", None)
    if cached is not None and cached[0] == (m, top.kind, repr(top.params), repr(top.edges)):
        e, pos = cached[1]
    else:
        e, pos = build_edges(top.kind, m, top.params, top.edges)
    return topology_from_edges(m, e, top.pinned, kind=top.kind,
                               params={**default_params(top.kind, m), **top.params}, positions=pos)
