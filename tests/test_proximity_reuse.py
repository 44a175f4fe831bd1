"""The proximity grid reused between steps (issue #11, ``backends/taichi/proximity.py``).

The grid and the per-step launch's neighbour lists reach the search radius s plus a skin k and
are rebuilt only once an agent has moved k / 2. These tests hold the reuse to what it promises:
every step's results equal those of a grid built afresh at that step, bit for bit, in both launch
styles; the build is reused while it holds and redone once it does not; a pair that closes from
just inside s + k to s without a rebuild is still found; and lists that outgrow their room are
grown without changing a number.
"""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle.features.proximity import grid as P

KW = dict(search_radius=0.5, collision_distance=0.2, safety_radius=0.4, gain=2.0, max_accel=3.0,
          damping=1.5)


@pytest.fixture(scope="module")
def grid():
    from ti_encircle.backends.taichi.engine import ensure_taichi  # the one place the tests start Taichi

    ensure_taichi("cpu")
    from ti_encircle.features.proximity import grid_kernels as proximity_kernels

    return proximity_kernels


def _walk(seed, n=300, steps=40, spread=4.0, step=0.002):
    """(steps, 2, n, 4) positions and velocities of a random walk, one jump in the middle."""
    rng = np.random.default_rng(seed)
    pos = np.empty((steps, 2, n, 4))
    pos[0, :, :, :2] = rng.uniform(-spread, spread, (2, n, 2))
    pos[:, :, :, 2:] = rng.normal(0.0, 1.0, (steps, 2, n, 2))
    for k in range(1, steps):
        pos[k, :, :, :2] = pos[k - 1, :, :, :2] + rng.normal(0.0, step, (2, n, 2))
    pos[steps // 2:, 1, 3, :2] += 0.3  # agent 3 of member 1 jumps past k / 2: member 1 rebuilds
    tgt = rng.uniform(-1.0, 1.0, (2, 4))
    return pos, tgt


@pytest.mark.parametrize("seed", [0, 1])
def test_every_reused_step_equals_a_fresh_grid(grid, seed):
    pos, tgt = _walk(seed)
    ws = {style: P.allocate_workspace(2, pos.shape[2]) for style in ("fused", "per_step")}
    for k in range(pos.shape[0]):
        fresh = grid.proximity(pos[k], tgt, style="per_step", skin=0.0, **KW)
        for style in ("fused", "per_step"):
            got = grid.proximity(pos[k], tgt, style=style, block=7, workspace=ws[style], **KW)
            for key in ("min_distance", "pair", "n_collisions", "acc"):
                np.testing.assert_array_equal(got[key], fresh[key], err_msg=f"{style} {key} {k}")
    for style in ("fused", "per_step"):
        builds = grid.proximity(pos[-1], tgt, style=style, workspace=ws[style], **KW)["builds"]
        # member 0's agents move about 0.013 m in 40 steps (k / 2 = 0.125 m): one build; member 1
        # also rebuilds after its jump
        assert builds.tolist() == [1, 2], style
    assert (fresh["n_collisions"] > 0).all()  # the layouts have pairs within the radii


@pytest.mark.parametrize("style", ["fused", "per_step"])
def test_a_pair_closing_within_the_skin_is_found_without_a_rebuild(grid, style):
    s = KW["search_radius"]
    k = P.SKIN_FRACTION * s
    far = np.array([[[0.0, 0.0], [s + 0.999 * k, 0.0], [5.0, 5.0]]])
    tgt = np.array([[9.0, 9.0]])
    kw = {**KW, "damping": 0.0}
    ws = P.allocate_workspace(1, 3)
    first = grid.proximity(far, tgt, style=style, workspace=ws, **kw)
    assert first["min_distance"][0] == np.inf  # s + 0.999 k apart: beyond the search radius
    near = far.copy()
    near[0, 0, 0] += 0.4996 * k  # each moves just under k / 2 towards the other: now a hair
    near[0, 1, 0] -= 0.4996 * k  # within s
    got = grid.proximity(near, tgt, style=style, workspace=ws, **kw)
    assert got["builds"].tolist() == [1]  # no rebuild
    assert got["pair"].tolist() == [[0, 1]]
    assert got["min_distance"][0] == pytest.approx(s - 0.0002 * k, rel=1e-12)
    fresh = grid.proximity(near, tgt, style=style, **kw)
    for key in ("min_distance", "pair", "n_collisions", "acc"):
        np.testing.assert_array_equal(got[key], fresh[key], err_msg=key)


@pytest.mark.parametrize("style", ["fused", "per_step"])
def test_lists_that_outgrow_their_room_are_grown(grid, monkeypatch, style):
    monkeypatch.setattr(P, "LIST_ENTRIES_PER_AGENT", 1)  # a crowd needs many more per agent
    rng = np.random.default_rng(3)
    pos = rng.uniform(-0.6, 0.6, (2, 200, 2))
    tgt = rng.uniform(-0.5, 0.5, (2, 2))
    kw = {**KW, "damping": 0.0}
    ws = P.allocate_workspace(2, 200)
    cells = grid.proximity(pos, tgt, style=style, workspace=ws, **kw)  # no room: over the cells
    assert cells["builds"].tolist() == [1, 1]
    lists = ws["lists"]
    assert lists.shape[1] - 201 >= (lists[:, 200] - 201).max() > 200  # grown (it had 200)
    again = grid.proximity(pos, tgt, style=style, workspace=ws, **kw)  # rebuilt, with lists
    assert again["builds"].tolist() == [2, 2] and ws["lists"] is lists
    for key in ("min_distance", "pair", "n_collisions", "acc"):
        np.testing.assert_array_equal(again[key], cells[key], err_msg=key)
    assert (cells["n_collisions"] > 0).all()


def test_bad_skin(grid):
    with pytest.raises(ValueError, match="skin"):
        P.pack_params(3, search_radius=0.5, collision_distance=0.2, skin=-1.0)
