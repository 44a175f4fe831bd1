"""Tests of ti_encircle.topology: generators, CSR export, pinning, H and its spectrum."""

import math

import networkx as nx
import numpy as np
import pytest

from ti_encircle import topology as topo
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError


def laplacian_eigs(t: topo.Topology) -> np.ndarray:
    return np.linalg.eigvalsh(t.H.toarray() - np.diag(t.a0))


def make(kind, m, pinned=(1,), params=None, edges=None):
    e, pos = topo.build_edges(kind, m, params, edges)
    return topo.topology_from_edges(m, e, list(pinned), kind=kind, params=params, positions=pos)


@pytest.mark.parametrize("kind, ref", [
    ("ring", lambda m: nx.cycle_graph(m)), ("path", lambda m: nx.path_graph(m)),
    ("star", lambda m: nx.star_graph(m - 1)), ("complete", lambda m: nx.complete_graph(m))])
def test_generators_match_networkx(kind, ref):
    m = 7
    g = topo.build_graph(kind, m)
    assert sorted(g.nodes) == list(range(1, m + 1))
    expect = nx.relabel_nodes(ref(m), {i: i + 1 for i in range(m)})
    assert nx.utils.graphs_equal(g, expect)


def test_grid_numbering_and_random_kinds_seeded():
    g = topo.build_graph("grid", 6, {"rows": 2, "cols": 3})
    expect = nx.relabel_nodes(nx.grid_2d_graph(2, 3), lambda rc: rc[0] * 3 + rc[1] + 1)
    assert nx.utils.graphs_equal(g, expect)
    for kind in ("erdos_renyi", "watts_strogatz", "barabasi_albert", "random_geometric"):
        e1, _ = topo.build_edges(kind, 50, {"seed": 3})
        e2, _ = topo.build_edges(kind, 50, {"seed": 3})
        np.testing.assert_array_equal(e1, e2)


def test_random_geometric_matches_brute_force():
    e, pos = topo.build_edges("random_geometric", 60, {"radius": 0.25, "seed": 1})
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    i, j = np.nonzero(np.triu(d <= 0.25, k=1))
    np.testing.assert_array_equal(e, np.column_stack([i, j]) + 1)


def test_csr_export():
    t = make("star", 5)
    assert t.indptr.dtype == np.int32 and t.indices.dtype == np.int32
    assert t.indptr.shape == (6,) and t.indices.shape == (8,)
    np.testing.assert_array_equal(t.indptr, [0, 4, 5, 6, 7, 8])
    np.testing.assert_array_equal(t.indices, [1, 2, 3, 4, 0, 0, 0, 0])
    np.testing.assert_array_equal(t.degree, [4, 1, 1, 1, 1])
    assert (t.n_edges, t.max_degree, t.max_row_abs_sum) == (4, 4, 9.0)
    np.testing.assert_array_equal(t.a0, [1, 0, 0, 0, 0])
    h = t.H.toarray()
    np.testing.assert_array_equal(h, h.T)
    np.testing.assert_array_equal(h.sum(axis=1), t.a0)  # L has zero row sums
    assert max(np.abs(h).sum(axis=1)) <= t.max_row_abs_sum
    assert t.graph.number_of_edges() == 4 and t.diameter == 2


@pytest.mark.parametrize("m", [3, 4, 9])
def test_laplacian_spectra(m):
    k = np.arange(m)
    np.testing.assert_allclose(laplacian_eigs(make("ring", m)),
                               np.sort(2 - 2 * np.cos(2 * np.pi * k / m)), atol=1e-12)
    np.testing.assert_allclose(laplacian_eigs(make("path", m)),
                               np.sort(2 - 2 * np.cos(np.pi * k / m)), atol=1e-12)
    # star K_{1,m-1}: 0, 1 (m-2 times), m
    np.testing.assert_allclose(laplacian_eigs(make("star", m)), [0] + [1] * (m - 2) + [m],
                               atol=1e-12)
    np.testing.assert_allclose(laplacian_eigs(make("complete", m)), [0] + [m] * (m - 1),
                               atol=1e-12)


@pytest.mark.parametrize("m", [4, 7, 12])
def test_pinned_spectra_closed_form(m):
    k = np.arange(1, m + 1)
    # path pinned at follower 1: 2 - 2 cos((2k-1) pi / (2M+1)) (Dirichlet at one end)
    t = make("path", m)
    np.testing.assert_allclose(np.linalg.eigvalsh(t.H.toarray()),
                               np.sort(2 - 2 * np.cos((2 * k - 1) * np.pi / (2 * m + 1))), atol=1e-12)
    assert t.lambda_min_h == pytest.approx(2 - 2 * math.cos(math.pi / (2 * m + 1)), rel=1e-10)
    # ring with every follower pinned: H = L + I
    t = make("ring", m, pinned=range(1, m + 1))
    assert t.lambda_min_h == pytest.approx(1.0)
    assert t.lambda_max_h == pytest.approx(1 + 2 - 2 * math.cos(2 * math.pi * (m // 2) / m))
    # star pinned at its centre: 1 (m-2 times) and the roots of x^2 - (m+1) x + 1 (symmetric modes)
    t = make("star", m)
    disc = math.sqrt((m + 1) ** 2 - 4)
    np.testing.assert_allclose(np.linalg.eigvalsh(t.H.toarray()),
                               [((m + 1) - disc) / 2] + [1] * (m - 2) + [((m + 1) + disc) / 2])


@pytest.mark.slow  # ~15-45 s; test_sparse_matches_dense_above_threshold covers the sparse path by default
def test_sparse_eigensolver_large_ring_and_path():
    m = 5_000  # H = L + I: spectrum 3 - 2cos(2 pi k / M), dense clusters at both ends
    ring = make("ring", m, pinned=range(1, m + 1))
    assert ring.lambda_min_h == pytest.approx(1.0, rel=1e-4) and ring.lambda_min_h >= 1 - 1e-12
    assert ring.lambda_max_h == pytest.approx(5.0, rel=1e-4) and ring.lambda_max_h <= 5 + 1e-12
    m = 100_000
    # pinned at one node: an isolated top mode localised at follower 1, lambda = 2 + sqrt(2^2 + 1)
    # (a unit impurity on an infinite chain, x_j ~ (-1)^j r^|j|; the finite-M correction ~ r^M)
    ring = make("ring", m, pinned=[1])
    assert ring.lambda_max_h == pytest.approx(2 + math.sqrt(5), rel=1e-10)
    path = make("path", m)  # pinned at one end
    assert path.lambda_min_h == pytest.approx(2 - 2 * math.cos(math.pi / (2 * m + 1)), rel=1e-5)
    assert path.lambda_max_h == pytest.approx(2 + 2 * math.cos(math.pi / (2 * m + 1)), rel=1e-8)


def test_sparse_matches_dense_above_threshold():
    m = topo.DENSE_EIG_MAX + 1
    t = make("ring", m, pinned=[1, 500])
    dense = np.linalg.eigvalsh(t.H.toarray())
    assert t.lambda_min_h == pytest.approx(dense[0], rel=1e-6)
    assert t.lambda_max_h == pytest.approx(dense[-1], rel=1e-8)


def test_large_graphs_build():
    """100,000-follower graphs build from edge arrays (speed is the bench's business, not a test's)."""
    base = dict(leader={"p0": [0, 0]}, followers={"count": 100_000, "init": {"distribution": "normal"}},
                integration={"record_interval": 30_000})  # 3,001 samples would need 34 GiB
    for kind in ("ring", "random_geometric"):
        cfg = load_config({**base, "topology": {"kind": kind}})
        t = topo.build_topology(cfg)
        assert t.n_followers == 100_000 and t.indptr[-1] == 2 * t.n_edges
    assert t.positions.shape == (100_000, 2) and t.params["seed"] == 0


def test_resolve_pinned_rules():
    g = topo.build_graph("star", 6)
    np.testing.assert_array_equal(topo.resolve_pinned([3, 1], g), [1, 3])
    np.testing.assert_array_equal(topo.resolve_pinned({"first": 2}, g), [1, 2])
    np.testing.assert_array_equal(topo.resolve_pinned({"evenly_spaced": 3}, g), [1, 3, 5])
    np.testing.assert_array_equal(topo.resolve_pinned({"highest_degree": 1}, g), [1])
    np.testing.assert_array_equal(
        topo.resolve_pinned({"highest_degree": 2}, n_followers=3, degree=[1, 2, 2]), [2, 3])
    with pytest.raises(ConfigError, match=r"topology.pinned\[1\]: follower 9 does not exist"):
        topo.resolve_pinned([1, 9], g)
    with pytest.raises(ConfigError, match="no follower is pinned"):
        topo.resolve_pinned([], g)
    with pytest.raises(ConfigError, match="only 6"):
        topo.resolve_pinned({"first": 7}, g)


def test_disconnected_reported():
    msg = topo.connectivity_error(4, [[1, 2]])
    assert msg == ("topology: follower graph is not connected (3 components: {1,2}, {3}, {4}); "
                   "Assumption 2.1 needs a connected graph; add edges that join the components")
    with pytest.raises(ConfigError, match="larger radius"):
        make("random_geometric", 30, params={"radius": 0.01, "seed": 0})
    assert topo.connectivity_error(3, [[1, 2], [2, 3]]) is None


def test_diameter_and_default_params():
    assert make("ring", 10).diameter == 5
    assert make("path", 10).diameter == 9
    assert topo.default_params("grid", 12) == {"rows": 3, "cols": 4}
    assert topo.default_params("erdos_renyi", 100)["p"] == pytest.approx(2 * math.log(100) / 100)
    assert topo.default_params("watts_strogatz", 4)["k"] == 2
    with pytest.raises(ConfigError, match="valid kinds"):
        topo.build_edges("hexagon", 4)
