"""The assembled topology: adjacency arrays, pinning, H = L + diag(a_i0) and its spectrum.

Arrays indexed by follower use the 0-based index q = i - 1 of follower i. Nothing here imports
the configuration (the flow is config -> topology): :func:`build_topology` only reads the fields of
a validated :class:`~ti_encircle.config.ScenarioConfig` it is given.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import networkx as nx
import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as sla

from ..errors import ConfigError
from .families import (adjacency_matrix, cached_edges, disconnected_message, graph_from_edges,
                       normalise_edges)
from .pinning import resolve_pinned

__all__ = ["DENSE_EIG_MAX", "DIAMETER_MAX", "arpack_start_vector", "Topology", "topology_from_edges", "build_topology",
           "link_endpoints"]

DENSE_EIG_MAX = 2000  # dense eigvalsh up to this many followers, sparse eigsh above
DIAMETER_MAX = 5000  # diameter is computed (BFS from every node) up to this many followers

_ARPACK_STAGES = ((1e-10, 50), (1e-4, 500))
#: Seed of ARPACK's start vector (:func:`arpack_start_vector`).
ARPACK_V0_SEED = 20220101


def arpack_start_vector(n: int) -> np.ndarray:
    """The start vector every ARPACK call of the project uses: (n,) float64, entries in [0.5, 1.5).

    Without one, ARPACK draws its start vector from a generator whose state lives in the process
    and advances with every call, so the same H gave a lambda_min(H) that depended on what ran
    before it in the process (measured: 1e-12 relative between an in-process sweep and the same
    sweep on Dask workers), and through it the bounds (11), (17) and the implicit scheme's
    over-relaxation factor. This one depends on n only. Its entries are positive, so it is not
    orthogonal to the Perron vector of H^-1 (the eigenvector of lambda_min(H), positive for a
    connected graph), and being drawn at random it is almost surely not orthogonal to any other.
    """
    return np.random.default_rng(ARPACK_V0_SEED).uniform(0.5, 1.5, size=int(n))


def _arpack_extreme(op, which: str, stages=_ARPACK_STAGES) -> float:
    """Extreme eigenvalue of a symmetric operator by ARPACK, loosening the tolerance in stages.

    An isolated extreme eigenvalue converges at the first stage (tol 1e-10). One inside a dense
    cluster (large regular graphs with many pinned followers) only meets a looser residual test;
    its Ritz value is then still within about the tolerance (relative) of the true one (about 1e-5
    for a pinned-everywhere ring of 100,000).
    """
    for n, (tol, maxiter) in enumerate(stages):
        try:
            return float(sla.eigsh(op, k=1, which=which, return_eigenvectors=False, tol=tol,
                                   maxiter=maxiter, v0=arpack_start_vector(op.shape[0]))[0])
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
        return graph_from_edges(self.n_followers, self.edges)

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
    e = normalise_edges(edges, m)
    adj = adjacency_matrix(m, e)
    msg = disconnected_message(m, adj, kind, params)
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


def build_topology(cfg) -> Topology:
    """The :class:`Topology` of a validated configuration.

    The graph comes from :func:`~ti_encircle.topology.families.cached_edges` with the resolved
    parameters, so the graph that validation built for its connectivity check is reused (a graph
    of 100,000 followers is built once).

    Parameters
    ----------
    cfg : ti_encircle.config.ScenarioConfig
        Validated (:func:`~ti_encircle.config.load_config`).

    Returns
    -------
    Topology

    Raises
    ------
    ConfigError
        Parameters that do not fit M, a disconnected graph or no follower pinned.
    """
    top = cfg.topology
    m = cfg.followers.count
    params = top.resolved_params(m)
    e, pos = cached_edges(top.kind, m, params, top.edges)
    return topology_from_edges(m, e, top.pinned, kind=top.kind, params=params, positions=pos)


def link_endpoints(indptr, indices) -> tuple[np.ndarray, np.ndarray]:
    """(receiver, sender) agent numbers of the ``E = nnz + M`` link slots of a graph.

    Parameters
    ----------
    indptr : array_like
        (M + 1,) CSR row pointers of the follower graph (row q = follower q + 1).
    indices : array_like
        (nnz,) CSR column indices, 0-based follower indices.

    Returns
    -------
    receiver, sender : numpy.ndarray
        (E,) int64 each; the last M slots are the leader's links (sender 0).
    """
    indptr = np.asarray(indptr, dtype=np.int64)
    m = len(indptr) - 1
    rows = np.repeat(np.arange(1, m + 1, dtype=np.int64), np.diff(indptr))
    recv = np.concatenate([rows, np.arange(1, m + 1, dtype=np.int64)])
    send = np.concatenate([np.asarray(indices, dtype=np.int64) + 1, np.zeros(m, np.int64)])
    return recv, send
