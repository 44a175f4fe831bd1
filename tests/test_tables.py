"""result.to_dataframe() and result.to_xarray(): shapes and values match the arrays."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ti_encircle.results.tables import COMPONENT_QUANTITIES, QUANTITIES, TARGET_AGENT

pd = pytest.importorskip("pandas")
SHORT = ["integration.t_final=0.5", "integration.dt=1e-3", "integration.record_interval=10"]


def test_dataframe_long_form_matches_the_arrays(paper_runs):
    res = paper_runs("paper.yaml", *SHORT)
    df = res.to_dataframe()
    r, n, m = len(res.t), res.n_agents, res.n_followers
    # configs/paper.yaml records the observers' components (output.observer_components)
    names = QUANTITIES + COMPONENT_QUANTITIES
    per_q = {q: (n + 1 if q in ("x", "y", "vx", "vy", "ax", "ay") else
                 m if q.endswith("obs_error") or q in COMPONENT_QUANTITIES else n) for q in names}
    assert list(df.columns) == ["t", "agent", "quantity", "value"]
    assert len(df) == r * sum(per_q.values())
    assert list(df["quantity"].cat.categories) == list(names)
    for q, (arr, agents) in {
        "vy": (np.concatenate([res.target[:, 3:4], res.agents[:, :, 3]], axis=1), [TARGET_AGENT, *range(n)]),
        "u_x": (res.u[:, :, 0], range(n)),
        "s_y": (res.s[:, :, 1], range(n)),
        "leader_obs_error": (res.leader_obs_error, range(1, n)),
        "slot_angle_error": (res.formation["slot_angle_error"], range(n)),
    }.items():
        sub = df[df["quantity"] == q]
        wide = sub.pivot(index="t", columns="agent", values="value")
        assert list(wide.columns) == list(agents)
        np.testing.assert_array_equal(wide.index.to_numpy(), res.t)
        np.testing.assert_array_equal(wide.to_numpy(), arr, err_msg=q)
    one = res.to_dataframe(["target_obs_error"])
    assert len(one) == r * m and set(one["agent"]) == set(range(1, n))
    with pytest.raises(ValueError, match="unknown quantities"):
        res.to_dataframe(["speed"])


def test_xarray_dims_values_and_config(paper_runs):
    pytest.importorskip("xarray")
    res = paper_runs("paper.yaml", *SHORT)
    ds = res.to_xarray()
    r, n = len(res.t), res.n_agents
    assert dict(ds.sizes) == {"time": r, "agent": n, "component": 6, "axis": 2}
    assert ds["state"].dims == ("time", "agent", "component")
    np.testing.assert_array_equal(ds["state"].values, res.agents)
    np.testing.assert_array_equal(ds["state"].sel(component="vx").values, res.agents[:, :, 2])
    np.testing.assert_array_equal(ds["target"].values, res.target)
    np.testing.assert_array_equal(ds["u"].values, res.u)
    np.testing.assert_array_equal(ds["target_obs_error"].values[:, 1:], res.target_obs_error)
    assert np.isnan(ds["target_obs_error"].values[:, 0]).all()
    np.testing.assert_array_equal(ds["distance_error"].values, res.formation["distance_error"])
    np.testing.assert_array_equal(ds["time"].values, res.t)
    assert json.loads(ds.attrs["config"]) == json.loads(json.dumps(res.config.to_dict()))
    assert ds.attrs["scheme"] == res.scheme == "implicit" and ds.attrs["n_followers"] == 4  # auto resolved
    assert ds.attrs["settling_time_target_observer"] == res.settling_time["target_observer"] or (
        res.settling_time["target_observer"] is None)


def test_study_results_from_python_as_dataframes(tmp_path):
    """``ti_encircle.sweep(...).to_dataframe()`` is the folder's table; ``compare``'s table and
    runs come as DataFrames too."""
    import ti_encircle
    from ti_encircle import studies

    from helpers import PAPER, TINY

    exp = {"base": {"config": str(PAPER), "overrides": dict(TINY)},
           "axes": {"topology.kind": ["ring", "path"]}}
    sw = ti_encircle.sweep(exp, tmp_path / "sw", figures=False)
    df = sw.to_dataframe()
    assert list(df["topology.kind"]) == ["ring", "path"]
    assert df.equals(studies.load_results(tmp_path / "sw"))
    cmp = ti_encircle.compare(["ring", "complete"], followers=4, seeds=2, overrides={
        "integration.t_final": 0.5, "integration.dt": 1e-2, "integration.scheme": "implicit"})
    assert sorted(cmp.to_dataframe()["topology"]) == ["complete", "ring"]
    assert len(cmp.to_dataframe(per_run=True)) == 4
