"""The graph cache and parameter resolution of ti_encircle.topology: validation and build_topology
share one build, keyed by the graph's inputs, and the user's ``topology.params`` stay as written."""

import copy

import numpy as np
import pytest

from ti_encircle import topology as topo
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError
from ti_encircle.topology import families

BASE = {
    "leader": {"p0": [-3.0, 2.0]},
    "followers": {"count": 6, "init": {"distribution": "uniform_box", "seed": 1}},
    "topology": {"kind": "grid", "params": {"rows": 2}, "pinned": [1]},
}


@pytest.fixture(autouse=True)
def fresh_cache():
    topo.clear_graph_cache()
    yield
    topo.clear_graph_cache()


def test_same_inputs_same_graph_object_other_inputs_other_graph():
    a = topo.cached_edges("watts_strogatz", 40, {"k": 4, "p": 0.1, "seed": 3})
    b = topo.cached_edges("watts_strogatz", 40, {"seed": 3, "p": 0.1, "k": 4})  # order is no input
    assert b is a and b[0] is a[0]
    for other in [("watts_strogatz", 40, {"k": 4, "p": 0.1, "seed": 4}),
                  ("watts_strogatz", 41, {"k": 4, "p": 0.1, "seed": 3}),
                  ("watts_strogatz", 40, {"k": 6, "p": 0.1, "seed": 3})]:
        c = topo.cached_edges(*other)
        assert c is not a and c[0] is not a[0]
    assert not np.array_equal(topo.cached_edges("watts_strogatz", 40, {"k": 4, "p": 0.1, "seed": 4})[0],
                              a[0])
    e1 = topo.cached_edges("edges", 3, None, [[1, 2], [2, 3]])
    assert topo.cached_edges("edges", 3, None, [[1, 2], [2, 3]]) is e1
    assert topo.cached_edges("edges", 3, None, [[1, 2], [1, 3]]) is not e1
    # the cached arrays are shared, so nobody may write into them
    with pytest.raises(ValueError):
        a[0][0, 0] = 99
    np.testing.assert_array_equal(a[0], topo.build_edges("watts_strogatz", 40,
                                                         {"k": 4, "p": 0.1, "seed": 3})[0])


def test_random_geometric_positions_are_cached_with_the_edges():
    e, pos = topo.cached_edges("random_geometric", 200, {"radius": 0.2, "seed": 5})
    e2, pos2 = topo.cached_edges("random_geometric", 200, {"radius": 0.2, "seed": 5})
    assert e2 is e and pos2 is pos and not pos.flags.writeable


def test_cache_is_bounded(monkeypatch):
    monkeypatch.setattr(families, "GRAPH_CACHE_ENTRIES", 2)
    first = topo.cached_edges("ring", 10)
    topo.cached_edges("ring", 11)
    assert topo.cached_edges("ring", 10) is first  # used again: now the most recent
    topo.cached_edges("ring", 12)  # drops ring 11, the least recently used
    assert topo.cached_edges("ring", 10) is first
    monkeypatch.setattr(families, "GRAPH_CACHE_BYTES", 0)  # over the budget: only the latest stays
    big = topo.cached_edges("ring", 13)
    assert topo.cached_edges("ring", 13) is big
    assert topo.cached_edges("ring", 10) is not first


def test_validation_and_build_topology_build_the_graph_once(monkeypatch):
    calls = []
    real = families.build_edges

    def counting(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(families, "build_edges", counting)
    cfg = load_config(BASE)
    assert len(calls) == 1  # the connectivity check of Assumption 2.1
    t = topo.build_topology(cfg)
    t2 = topo.build_topology(cfg)
    assert len(calls) == 1  # both reused the validation's graph
    assert t.params == t2.params == {"rows": 2, "cols": 3} and t.n_edges == 7
    load_config(BASE, ["topology.params.rows=3"])  # other inputs: another graph
    assert len(calls) == 2


def test_validating_leaves_params_as_the_user_wrote_them():
    raw = copy.deepcopy(BASE)
    cfg = load_config(raw)
    assert raw == BASE  # the source is not touched
    assert cfg.topology.params == {"rows": 2}  # as written: no defaults filled in, cols not solved
    assert cfg.topology.resolved_params(6) == {"rows": 2, "cols": 3}
    assert cfg.to_dict()["topology"]["params"] == {"rows": 2, "cols": 3}  # records what was built
    assert cfg.topology.params == {"rows": 2}
    rnd = copy.deepcopy(BASE)
    rnd["topology"] = {"kind": "erdos_renyi", "params": {"seed": 2, "p": 0.9}}
    cfg = load_config(rnd)
    assert cfg.topology.params == {"seed": 2, "p": 0.9}
    assert cfg.to_dict()["topology"]["params"] == {"p": 0.9, "seed": 2}
    # what to_dict records loads back to the same configuration
    assert load_config(cfg.to_dict()).to_dict() == cfg.to_dict()


def test_resolve_params_reports_with_yaml_paths_and_copies():
    given = {"cols": 4}
    p, errs = topo.resolve_params("grid", 6, given)
    assert given == {"cols": 4} and p == {"rows": 1, "cols": 4}
    assert errs == ["topology.params: grid with cols = 4 does not divide followers.count = 6"]
    p, errs = topo.resolve_params("watts_strogatz", 10, {"k": 3})
    assert p == {"k": 3, "p": 0.1, "seed": 0}
    assert errs == ["topology.params.k: watts_strogatz needs an even k with 2 <= k < M = 10, got 3"]
    assert topo.resolve_params("ring", 5, None) == ({}, [])
    bad = copy.deepcopy(BASE)
    bad["topology"]["params"] = {"rows": 4}
    with pytest.raises(ConfigError, match="grid with rows = 4 does not divide followers.count = 6"):
        load_config(bad)
