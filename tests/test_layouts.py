"""Seeded follower layouts (issue 26): the collision-free ``jittered_grid`` start and ensembles whose
members each draw their own layout (``ensemble.perturb.follower_layout``)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial import cKDTree

from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError
from ti_encircle.problem.batch import batch_problem
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology


def _grid_sets(count=60, spacing=0.6, seed=2, extra=""):
    return [f"followers.count={count}", "followers.p0=null", "topology.pinned=[1]",
            f"followers.init={{distribution: jittered_grid, spacing: {spacing}, seed: {seed}{extra}}}"]


def _starts(cfg):
    pb = build_problem(cfg, build_topology(cfg))
    return batch_problem(pb, cfg.ensemble) if cfg.ensemble is not None else pb


@settings(max_examples=10, deadline=None)
@given(count=st.integers(1, 400), spacing=st.floats(0.05, 3.0), frac=st.floats(0.0, 0.49),
       hole=st.floats(0.0, 5.0), seed=st.integers(0, 10_000))
def test_jittered_grid_keeps_its_spacing_and_its_hole(count, spacing, frac, hole, seed, configs_dir):
    cfg = load_config(configs_dir / "paper.yaml", _grid_sets(
        count, spacing, seed, f", jitter: {frac * spacing!r}, hole: {hole!r}, center: [1.0, -2.0]"))
    p = _starts(cfg).state0[0, 1:, :2]
    assert p.shape == (count, 2) and np.isfinite(p).all()
    if count > 1:
        d, _ = cKDTree(p).query(p, k=2)
        assert d[:, 1].min() >= spacing * (1 - 2 * frac) - 1e-9
    # every follower within jitter of a cell outside the hole: none nearer the centre than that
    assert np.hypot(p[:, 0] - 1.0, p[:, 1] + 2.0).min() >= hole - np.sqrt(2) * frac * spacing - 1e-9
    # the grid is the smallest that holds them: its half-width grows like sqrt(count) spacing
    side = np.abs(p - [1.0, -2.0]).max()
    assert side <= 0.5 * spacing * (np.sqrt(count + (2 * hole / spacing + 2) ** 2) + 2) + spacing


def test_each_member_draws_its_own_layout_and_is_the_single_run(configs_dir):
    sets = _grid_sets(seed=5)
    ens = _starts(load_config(configs_dir / "paper.yaml",
                              sets + ["ensemble={size: 3, perturb: {follower_layout: true}}"]))
    for b in range(3):
        one = _starts(load_config(configs_dir / "paper.yaml", _grid_sets(seed=5 + b)))
        np.testing.assert_array_equal(ens.state0[b], one.state0[0])
    assert not np.array_equal(ens.state0[0], ens.state0[1])
    # a chunk of the ensemble (a split across workers) draws the same members
    cfg = load_config(configs_dir / "paper.yaml", sets + ["ensemble={size: 3, perturb: {follower_layout: true}}"])
    part = batch_problem(build_problem(cfg, build_topology(cfg)), cfg.ensemble, members=range(1, 3))
    np.testing.assert_array_equal(part.state0, ens.state0[1:])


def test_an_ensemble_member_with_its_own_layout_runs_as_its_single_run(configs_dir):
    from ti_encircle import simulate

    sets = _grid_sets(count=12, seed=7) + ["integration.t_final=0.2", "integration.dt=0.001",
                                           "integration.record_interval=50",
                                           "integration.scheme=explicit"]
    ens = simulate(configs_dir / "paper.yaml", sets + [
        "ensemble={size: 2, perturb: {follower_layout: true}}"])
    one = simulate(configs_dir / "paper.yaml", _grid_sets(count=12, seed=8) + sets[4:])
    np.testing.assert_array_equal(ens.agents[1], one.agents)


@pytest.mark.parametrize("sets, words", [
    (["followers.init={distribution: jittered_grid, seed: 1}"], "followers.init.spacing: distribution jittered_grid needs"),
    (["followers.init={distribution: jittered_grid, spacing: 0.4, jitter: 0.2}"], "followers.init.jitter: 0.2 m is not below half"),
    (["followers.init={distribution: jittered_grid, spacing: 0.4, radius: 3}"], "followers.init.radius: not used by distribution jittered_grid"),
    (["followers.init={distribution: uniform_disk, hole: 1}"], "followers.init.hole: only used by distribution jittered_grid"),
])
def test_bad_layouts_say_what_to_do(sets, words, configs_dir):
    with pytest.raises(ConfigError) as exc:
        load_config(configs_dir / "paper.yaml", ["followers.count=10", "followers.p0=null",
                                                 "topology.pinned=[1]"] + sets)
    assert words in str(exc.value)


def test_a_layout_per_member_needs_a_layout(configs_dir):
    with pytest.raises(ConfigError) as exc:
        load_config(configs_dir / "paper.yaml", ["ensemble={size: 2, perturb: {follower_layout: true}}"])
    assert "ensemble.perturb.follower_layout" in str(exc.value) and "followers.init" in str(exc.value)
