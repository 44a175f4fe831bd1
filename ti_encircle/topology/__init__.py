"""Follower communication graph, pinning to the leader and the matrix H = L + diag(a_i0).

Followers are numbered 1..M as in the paper. :mod:`.families` holds the graph kinds, their
parameters (:func:`resolve_params`), the edge lists and the graph cache (:func:`cached_edges`) and
the connectivity check; :mod:`.pinning` the pinning rules; :mod:`.matrix` the assembled
:class:`Topology` (CSR arrays, H, its spectrum) and :func:`build_topology`.
"""

from __future__ import annotations

from .families import (KINDS, RANDOM_KINDS, build_edges, build_graph, cached_edges,
                       clear_graph_cache, connectivity_error, default_params, resolve_params)
from .matrix import DENSE_EIG_MAX, DIAMETER_MAX, Topology, build_topology, topology_from_edges
from .pinning import check_pinned, resolve_pinned

__all__ = [
    "KINDS",
    "RANDOM_KINDS",
    "DENSE_EIG_MAX",
    "DIAMETER_MAX",
    "Topology",
    "default_params",
    "resolve_params",
    "build_edges",
    "cached_edges",
    "clear_graph_cache",
    "build_graph",
    "connectivity_error",
    "check_pinned",
    "resolve_pinned",
    "topology_from_edges",
    "build_topology",
]
