"""Collisions over time (issue 26, item 4; docs/collisions.md, "Collisions over time"): per recorded
sample, the closest pair's distance and the pairs closer than two vehicle radii, recorded by the
proximity stage of both backends, in ``timeseries.npz``, ``to_dataframe`` and ``to_xarray``; a
figure of them; ``animate`` circling at the run's own contact distance.

The crowded start (60 followers in a 3 m box) collides from about 0.7 s on without avoidance: over
its first second Taichi equals the NumPy reference (before close encounters amplify the rounding),
in both launches and both schemes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config

from crowded import crowded_raw

T_FINAL = 1.0


def _cfg(scheme="explicit", launch="fused_loop", backend="taichi", safety=False,
         t_final_override=None, **extra):
    raw = crowded_raw(safety, t_final=t_final_override or T_FINAL, scheme=scheme, **extra)
    raw["integration"].update(launch=launch, backend=backend, record_interval=20)
    return load_config(raw)


def _brute(res):
    """(min distance within the search radius or inf, pairs closer than 2 rho) per record, from
    the recorded positions (agents and the target)."""
    p = np.concatenate([res.agents[:, :, :2], res.target[:, None, :2]], axis=1)
    d = np.hypot(*(p[:, :, None, :] - p[:, None, :, :]).transpose(3, 0, 1, 2))
    iu = np.triu_indices(p.shape[1], 1)
    d = d[:, iu[0], iu[1]]
    s = res.config.safety
    search = max(0.2, s.radius if s is not None else 0.0)
    close = np.where(d <= search * (1 + 1e-6), d, np.inf).min(axis=1)
    return close, (d < 0.2).sum(axis=1)


@pytest.fixture(scope="module")
def reference():
    return simulate(_cfg(backend="numpy"))


@pytest.mark.parametrize("launch", ["fused_loop", "per_step"])
def test_taichi_records_what_numpy_records(reference, launch):
    res = simulate(_cfg(launch=launch))
    assert res.min_distance.shape == res.colliding_pairs.shape == res.t.shape
    assert res.colliding_pairs.dtype == np.int64
    np.testing.assert_array_equal(np.isinf(res.min_distance), np.isinf(reference.min_distance))
    fin = np.isfinite(res.min_distance)
    assert fin.sum() > 5 and (res.colliding_pairs > 0).sum() > 3  # the crowd does collide
    np.testing.assert_allclose(res.min_distance[fin], reference.min_distance[fin], rtol=0,
                               atol=1e-9)
    np.testing.assert_array_equal(res.colliding_pairs, reference.colliding_pairs)
    # the statistics over every step agree with the samples
    assert res.stats["collision_min_distance"] <= res.min_distance.min()
    assert res.stats["collision_max_pairs"] >= res.colliding_pairs.max()


def test_the_record_is_the_recorded_states_proximity(reference):
    close, pairs = _brute(reference)
    np.testing.assert_array_equal(reference.colliding_pairs, pairs)
    np.testing.assert_allclose(reference.min_distance, close, rtol=1e-12)


def _implicit_pair(**kw):
    return (simulate(_cfg(scheme="implicit", safety=True, **kw)),
            simulate(_cfg(scheme="implicit", safety=True, backend="numpy", **kw)))


def test_implicit_with_avoidance_agrees_on_a_short_case():
    a, b = _implicit_pair(count=8, t_final_override=0.04)
    assert np.isfinite(b.min_distance).all()  # the target 0.28 m from its nearest agent, d_s 0.3
    np.testing.assert_allclose(a.min_distance, b.min_distance, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(a.colliding_pairs, b.colliding_pairs)


@pytest.mark.slow
def test_implicit_with_avoidance_agrees_too():
    a, b = _implicit_pair()
    fin = np.isfinite(b.min_distance)
    assert fin.sum() > 5
    np.testing.assert_array_equal(np.isfinite(a.min_distance), fin)
    np.testing.assert_allclose(a.min_distance[fin], b.min_distance[fin], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(a.colliding_pairs, b.colliding_pairs)


def test_an_ensemble_member_equals_its_single_run():
    single = simulate(_cfg())
    ens = simulate(load_config({**_cfg().to_dict(), "ensemble": {"size": 2, "seed": 1}}))
    assert ens.min_distance.shape == (2, len(ens.t))
    for b in range(2):
        np.testing.assert_array_equal(ens.min_distance[b], single.min_distance)
        np.testing.assert_array_equal(ens.colliding_pairs[b], single.colliding_pairs)
    pytest.importorskip("pandas")
    df = ens.to_dataframe()
    assert len(df) == 2 * 2 * len(ens.t)
    sel = df[(df.quantity == "colliding_pairs") & (df.member == 1)]
    np.testing.assert_array_equal(sel.value.to_numpy(), ens.colliding_pairs[1])
    np.testing.assert_array_equal(sel.t.to_numpy(), ens.t)


def test_without_a_vehicle_nothing_is_recorded_and_files_round_trip(reference, tmp_path):
    plain = simulate("configs/paper.yaml", ["integration.t_final=0.1",
                                            "integration.backend=numpy"])
    assert plain.min_distance is None and plain.colliding_pairs is None
    assert "collisions_over_time" not in plain.plot()
    from ti_encircle.results.load import load

    reference.save(tmp_path / "run", figures=False)
    with np.load(tmp_path / "run" / "timeseries.npz") as z:
        assert z["colliding_pairs"].dtype == np.int64
        np.testing.assert_array_equal(z["min_distance"], reference.min_distance)
    back = load(tmp_path / "run")
    np.testing.assert_array_equal(back.colliding_pairs, reference.colliding_pairs)
    np.testing.assert_array_equal(back.min_distance, reference.min_distance)


def test_the_tables_hold_the_collisions_over_time(reference):
    pytest.importorskip("pandas")
    from ti_encircle.results.tables import SWARM_AGENT

    df = reference.to_dataframe(["min_distance", "colliding_pairs"])
    assert len(df) == 2 * len(reference.t) and set(df.agent) == {SWARM_AGENT}
    np.testing.assert_array_equal(df[df.quantity == "colliding_pairs"].value.to_numpy(),
                                  reference.colliding_pairs)
    assert "min_distance" in set(reference.to_dataframe().quantity)
    pytest.importorskip("xarray")
    ds = reference.to_xarray()
    np.testing.assert_array_equal(ds["colliding_pairs"].values, reference.colliding_pairs)
    assert ds["min_distance"].attrs["units"] == "m"


def test_the_figure_marks_contact_and_counts_beneath(reference):
    fig = reference.plot()["collisions_over_time"]
    top, bottom = fig.axes
    assert any(math.isclose(line.get_ydata()[0], 0.2) for line in top.get_lines()
               if len(line.get_ydata()) == 2)  # the contact line at 2 radius
    assert "samples in contact" in top.get_title()
    assert bottom.get_ylabel().startswith("pairs in")


def test_animate_circles_at_the_runs_own_contact_distance(reference):
    from ti_encircle.plots.animation import RunView

    view = RunView.of(reference)
    assert view.contact == pytest.approx(0.2) and view.radius(None) == pytest.approx(0.2)
    assert view.radius(0.0) == 0.0 and view.radius(0.5) == 0.5
    plain = simulate("configs/paper.yaml", ["integration.t_final=0.1",
                                            "integration.backend=numpy"])
    assert RunView.of(plain).radius(None) == 0.0
