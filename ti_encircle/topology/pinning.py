"""Pinning to the leader (a_i0): the rules, their checks and the followers they pick.

Assumption 2.1 needs at least one follower that hears the leader. A rule is a list of follower
numbers or one of ``{first: k}``, ``{evenly_spaced: k}``, ``{highest_degree: k}`` (k a count or
``"sqrt"``: round(sqrt(M))).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import networkx as nx
import numpy as np

from ..errors import ConfigError

__all__ = ["check_pinned", "resolve_pinned"]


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
