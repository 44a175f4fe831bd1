"""The proximity grid (Taichi) against brute force and the k-d tree reference (issue #11).

Exactness, not speed: the grid must find exactly the pairs an O(N^2) check finds (cell borders,
coincident agents, shared hash buckets, huge coordinates), its two launch styles must agree bit
for bit, and its closest pair, collision count and repulsion must equal
:mod:`ti_encircle.features.proximity.numpy_pairs` (which shares no code with it; the repulsion to rounding,
since the two sum a agent's pushes in different orders).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ti_encircle.features.proximity import numpy_pairs as ref
from ti_encircle.features.proximity import grid as P


@pytest.fixture(scope="module")
def grid():
    from ti_encircle.backends.taichi.engine import ensure_taichi  # the one place the tests start Taichi

    ensure_taichi("cpu")
    from ti_encircle.features.proximity import grid_kernels as proximity_kernels

    return proximity_kernels


KW = dict(search_radius=0.5, collision_distance=0.2, safety_radius=0.4, gain=2.0, max_accel=3.0)


def _both_styles(grid, pos, tgt, **kw):
    a = grid.proximity(pos, tgt, style="fused", **kw)
    b = grid.proximity(pos, tgt, style="per_step", block=7, **kw)
    for key in a:  # same buckets, same order, same sums: identical
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    return a


def _agree(grid, pos, tgt, **kw):
    kw = {**KW, **kw}
    got = _both_styles(grid, pos, tgt, **kw)
    want = ref.proximity_reference(pos, tgt, **kw)
    np.testing.assert_array_equal(got["min_distance"], want["min_distance"])
    np.testing.assert_array_equal(got["pair"], want["pair"])
    np.testing.assert_array_equal(got["n_collisions"], want["n_collisions"])
    # pushes are at most max_accel; summed in different orders: a few ulps of that
    np.testing.assert_allclose(got["acc"], want["acc"], rtol=0, atol=1e-13 * kw["max_accel"])
    return got


def _layouts(seed):
    """Random layouts of every kind the grid must handle, (B, N, 2) with (B, 2) targets."""
    rng = np.random.default_rng(seed)
    out = []
    for n in (1, 2, 3, 5, 40, 400):
        for spread in (0.3, 3.0, 300.0):  # dense (every pair), medium, sparse and wide
            out.append((rng.uniform(-spread, spread, (2, n, 2)), rng.uniform(-1, 1, (2, 2))))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_grid_finds_exactly_the_brute_force_pairs(grid, seed):
    for pos, _ in _layouts(seed):
        for radius in (0.05, 0.5):
            found = grid.pairs_within(pos, radius)
            for b in range(pos.shape[0]):
                assert found[b] == ref.brute_force_pairs(pos[b], radius), (pos.shape, radius)


def test_agents_on_cell_borders_and_at_the_radius(grid):
    """Agents exactly on cell borders (relative to the leader) and pairs exactly at the radius."""
    radius = 0.25
    h = radius * (1.0 + P.CELL_MARGIN)
    k = np.arange(-6, 7)
    borders = np.stack(np.meshgrid(k * h, k * h), -1).reshape(-1, 2)  # on cell corners
    dyadic = np.stack(np.meshgrid(k * 0.25, k * 0.25), -1).reshape(-1, 2)  # d = 0.25 exactly
    for pts in (borders, dyadic, np.concatenate([borders, dyadic + [0.125, 0.0]])):
        for origin in ((0.0, 0.0), (0.1, -0.3), (1e6, 1e6)):
            pos = np.concatenate([[[0.0, 0.0]], pts])[None] + np.asarray(origin)
            assert grid.pairs_within(pos, radius)[0] == ref.brute_force_pairs(pos[0], radius)
    pos = np.concatenate([[[0.0, 0.0]], dyadic])[None]
    _agree(grid, pos, np.zeros((1, 2)), search_radius=0.25, collision_distance=0.25,
           safety_radius=0.25)


def test_coincident_agents(grid):
    pos = np.zeros((1, 7, 2))
    pos[0, 4:] = [1.0, 1.0]  # four at the origin, three at (1, 1)
    assert grid.pairs_within(pos, 0.1)[0] == ref.brute_force_pairs(pos[0], 0.1)
    got = _agree(grid, pos, np.array([[5.0, 5.0]]))
    assert got["min_distance"][0] == 0.0 and tuple(got["pair"][0]) == (0, 1)
    assert got["n_collisions"][0] == 6 + 3
    # coincident agents push along x, the larger index to +x: the pair separates
    two = _agree(grid, np.zeros((1, 2, 2)), np.array([[9.0, 9.0]]))
    np.testing.assert_array_equal(two["acc"][0], [[-2.0, 0.0], [2.0, 0.0]])


@pytest.mark.parametrize("seed", [3, 4])
def test_min_distance_collisions_and_repulsion_match_the_reference(grid, seed):
    for pos, tgt in _layouts(seed):
        _agree(grid, pos, tgt)
        _agree(grid, pos, tgt, include_target=False)


def test_one_member_equals_the_same_member_in_a_batch(grid):
    rng = np.random.default_rng(5)
    pos = rng.uniform(-2, 2, (4, 300, 2))
    tgt = rng.uniform(-1, 1, (4, 2))
    batch = grid.proximity(pos, tgt, **KW)
    for b in range(4):
        alone = grid.proximity(pos[b:b + 1], tgt[b:b + 1], **KW)
        for key in alone:
            np.testing.assert_array_equal(alone[key][0], batch[key][b])


def test_one_and_two_agents(grid):
    one = _agree(grid, np.array([[[0.0, 0.0]]]), np.array([[0.1, 0.0]]))
    assert tuple(one["pair"][0]) == (0, 1) and one["n_collisions"][0] == 1  # the target, j = N
    alone = _agree(grid, np.array([[[0.0, 0.0]]]), np.array([[0.1, 0.0]]), include_target=False)
    assert math.isinf(alone["min_distance"][0]) and tuple(alone["pair"][0]) == (-1, -1)
    assert alone["n_collisions"][0] == 0 and not alone["acc"].any()
    far = _agree(grid, np.array([[[0.0, 0.0], [3.0, 4.0]]]), np.array([[-9.0, 0.0]]))
    assert math.isinf(far["min_distance"][0]) and not far["acc"].any()
    near = _agree(grid, np.array([[[0.0, 0.0], [0.0, 0.15]]]), np.array([[-9.0, 0.0]]))
    assert near["min_distance"][0] == 0.15 and near["n_collisions"][0] == 1


def test_huge_coordinates(grid):
    rng = np.random.default_rng(6)
    cluster = rng.uniform(-1, 1, (1, 200, 2))
    for pos in (cluster + 1e12,  # a swarm far from the origin: cells relative to the leader
                np.concatenate([cluster, cluster[:, :50] + 1e15], axis=1),  # clamped cells
                np.concatenate([cluster, rng.uniform(-1e300, 1e300, (1, 20, 2))], axis=1)):
        for radius in (0.05, 0.3):
            assert grid.pairs_within(pos, radius)[0] == ref.brute_force_pairs(pos[0], radius)
        _agree(grid, pos, pos[:, 3] + 0.01)


def test_state_layout_and_float32(grid):
    """The grid reads columns 0, 1 of the engine's (B, N, 20) state, float64 or float32."""
    rng = np.random.default_rng(7)
    state = rng.uniform(-1, 1, (2, 100, 20))
    target = rng.uniform(-0.5, 0.5, (2, 6))
    full = grid.proximity(state, target, **KW)
    plain = grid.proximity(state[:, :, :2].copy(), target[:, :2].copy(), **KW)
    for key in full:
        np.testing.assert_array_equal(full[key], plain[key])
    s32 = state.astype(np.float32)
    got = grid.proximity(s32, target.astype(np.float32), **KW)
    want = ref.proximity_reference(s32.astype(np.float64), target.astype(np.float32), **KW)
    np.testing.assert_array_equal(got["pair"], want["pair"])
    np.testing.assert_allclose(got["acc"], want["acc"], atol=1e-12)


def test_repulsion_vanishes_at_the_safety_radius_and_is_bounded(grid):
    ds, k = 0.5, 2.0
    d = np.linspace(0.0, 2.0, 4001)
    mag = ref.pair_repulsion(d, ds, k)
    assert mag.max() == k and mag[0] == k  # bounded by k, reached at contact
    assert not mag[d >= ds].any()
    # C^1 at d_s: the slope k 2 (1 - d/ds)/ds -> 0
    eps = 1e-6
    assert ref.pair_repulsion(ds - eps, ds, k) / eps < 1e-5
    # on the grid: neighbours exactly at d_s (dyadic) push nothing; a crowd is capped
    ring = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.5], [-0.5, 0.0], [0.0, -0.5]])
    got = _agree(grid, ring[None], np.array([[9.0, 9.0]]), safety_radius=ds, gain=k)
    assert not got["acc"][0, 0].any()
    crowd = np.random.default_rng(8).uniform(-0.05, 0.05, (1, 50, 2))
    for cap in (0.5, 3.0):
        got = _agree(grid, crowd, np.array([[0.0, 0.0]]), safety_radius=ds, gain=k, max_accel=cap)
        assert np.hypot(got["acc"][0, :, 0], got["acc"][0, :, 1]).max() <= cap * (1 + 1e-15)
    # an agent alone between two symmetric neighbours feels nothing; pushes are equal and opposite
    pair = _agree(grid, np.array([[[0.0, 0.0], [0.3, 0.0]]]), np.array([[9.0, 9.0]]),
                  safety_radius=ds, gain=k, max_accel=10.0)
    np.testing.assert_allclose(pair["acc"][0, 0], -pair["acc"][0, 1], rtol=0, atol=1e-15)
    assert pair["acc"][0, 0, 0] == pytest.approx(-k * (1 - 0.3 / ds) ** 2)


def test_bad_parameters(grid):
    with pytest.raises(ValueError, match="search_radius"):
        P.pack_params(3, search_radius=0.1, collision_distance=0.2)
    with pytest.raises(ValueError, match="style"):
        grid.proximity(np.zeros((1, 2, 2)), np.zeros((1, 2)), style="x", **KW)
