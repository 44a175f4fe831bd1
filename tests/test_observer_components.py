"""``output.observer_components``: the observers' errors per follower, level and axis.

Recorded by both backends independently (backends/taichi/records.py, backends/numpy/records.py);
checked against each other to the cross-validation tolerance (tests/test_crossval.py explains it),
against the recorded norms (the max over levels of the components' 2-norm is the recorded error,
computed from the same state), and off against a run that never heard of the option (bit for bit).
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from ti_encircle import simulate
from ti_encircle.results.load import load

FIELDS = ("target", "agents", "u", "s", "target_obs_error", "leader_obs_error", "final_state",
          "final_target")
COMPONENTS = ("target_obs_components", "leader_obs_components")


def paper_cfg(configs_dir, scheme: str, launch: str = "auto", on: bool = True, t_final: float = 0.5) -> dict:
    cfg = yaml.safe_load((configs_dir / "paper.yaml").read_text())
    cfg["integration"].update(t_final=t_final, scheme=scheme, launch=launch)
    if scheme == "explicit":  # explicit Euler at the dt its band needs (paper.yaml's comment)
        cfg["integration"].update(dt=1e-4, record_interval=100)
    cfg["output"]["observer_components"] = on
    return cfg


def norms(comp: np.ndarray) -> np.ndarray:
    """max over levels of the (x, y) 2-norm: (T, M, 3, 2) -> (T, M)."""
    return np.sqrt((comp * comp).sum(axis=-1)).max(axis=-1)


CASES = [("explicit", "fused_loop"), ("explicit", "per_step"), ("implicit", "auto")]


@pytest.mark.parametrize("scheme,launch", CASES)
def test_taichi_and_numpy_record_the_same_components(configs_dir, scheme, launch):
    cfg = paper_cfg(configs_dir, scheme, launch)
    ti_res = simulate(cfg)
    cfg_np = copy.deepcopy(cfg)
    cfg_np["integration"]["backend"] = "numpy"
    np_res = simulate(cfg_np)
    r, m = len(ti_res.t), ti_res.n_followers
    for name in COMPONENTS:
        a, b = getattr(ti_res, name), getattr(np_res, name)
        assert a.shape == b.shape == (r, m, 3, 2)
        scale = max(1.0, float(np.abs(b).max()))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * scale, err_msg=name)
    for res in (ti_res, np_res):
        # the norms the runs record are the components' max-norm, from the same state
        np.testing.assert_allclose(norms(res.target_obs_components), res.target_obs_error, rtol=1e-14, atol=0)
        np.testing.assert_allclose(norms(res.leader_obs_components), res.leader_obs_error, rtol=1e-14, atol=0)
        # values: the target observer's error at t = 0 is phi(0) - x_T(0) = -x_T(0) (init: zero)
        np.testing.assert_array_equal(res.target_obs_components[0],
                                      np.broadcast_to(-res.target[0].reshape(3, 2), (m, 3, 2)))
        np.testing.assert_array_equal(res.leader_obs_components[0],
                                      np.broadcast_to(-res.agents[0, 0].reshape(3, 2), (m, 3, 2)))
        # and by the last record (0.5 s) the target observer has converged (it settles at
        # about 0.45 s)
        assert np.abs(res.target_obs_components[-1]).max() < 0.05


@pytest.mark.parametrize("scheme,launch", CASES + [("numpy-explicit", "auto"), ("numpy-implicit", "auto")])
def test_off_is_bit_identical_and_records_nothing(configs_dir, scheme, launch):
    backend = "numpy" if scheme.startswith("numpy") else "taichi"
    scheme = scheme.split("-")[-1]
    off = paper_cfg(configs_dir, scheme, launch, on=False, t_final=0.2)
    absent = copy.deepcopy(off)
    del absent["output"]["observer_components"]
    for c in (off, absent):
        c["integration"]["backend"] = backend
    on = copy.deepcopy(off)
    on["output"]["observer_components"] = True
    res_absent, res_off, res_on = simulate(absent), simulate(off), simulate(on)
    for res in (res_absent, res_off):
        assert res.target_obs_components is None and res.leader_obs_components is None
        assert "target_obs_components" not in res.arrays()
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(res_off, name), getattr(res_absent, name), err_msg=name)
        np.testing.assert_array_equal(getattr(res_on, name), getattr(res_absent, name), err_msg=name)
    assert res_on.stats == res_absent.stats


def test_an_ensemble_records_saves_and_loads_components_per_member(tmp_path, configs_dir):
    cfg = paper_cfg(configs_dir, "explicit", "fused_loop", t_final=0.1)
    cfg["ensemble"] = {"size": 3, "seed": 1, "perturb": {"observer_error": [0.1, 1.0]}}
    ens = simulate(cfg)
    assert ens.target_obs_components.shape == (3, len(ens.t), 4, 3, 2)
    state0 = ens.problem.state0
    for b in range(3):
        np.testing.assert_allclose(norms(ens.target_obs_components[b]), ens.target_obs_error[b], rtol=1e-14)
        np.testing.assert_allclose(norms(ens.leader_obs_components[b]), ens.leader_obs_error[b], rtol=1e-14)
        # member b starts from its own drawn observer states
        np.testing.assert_allclose(ens.target_obs_components[b, 0].reshape(4, 6),
                                   state0[b, 1:, 6:12] - ens.problem.target0[b], atol=1e-15)
    ens.save(tmp_path / "ens", figures=False)
    back = load(tmp_path / "ens")
    for name in COMPONENTS:
        np.testing.assert_array_equal(getattr(back, name), getattr(ens, name))


def test_saved_loaded_tabled_and_drawn(tmp_path, configs_dir):
    res = simulate(paper_cfg(configs_dir, "implicit", t_final=0.3))
    written = res.save(tmp_path / "run", formats=("png", "pdf", "svg"))
    for stem in ("target_observer_components", "leader_observer_components"):
        for ext in ("png", "pdf", "svg"):
            assert (tmp_path / "run" / f"{stem}.{ext}").stat().st_size > 1000
        assert stem in written
    back = load(tmp_path / "run")
    for name in COMPONENTS:
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name))
    # a file without the arrays (written before the option, or with it off) still loads
    with np.load(tmp_path / "run" / "timeseries.npz") as data:
        kept = {k: data[k] for k in data.files if k not in COMPONENTS}
    np.savez_compressed(tmp_path / "run" / "timeseries.npz", **kept)
    old = load(tmp_path / "run")
    assert old.target_obs_components is None and set(old.plot()) == {
        "trajectories", "target_observer_errors", "leader_observer_errors", "formation_errors"}

    pd = pytest.importorskip("pandas")
    xr = pytest.importorskip("xarray")
    df = res.to_dataframe(["target_obs_vy", "leader_obs_ax"])
    r, m = len(res.t), res.n_followers
    assert len(df) == 2 * r * m
    sel = df[df.quantity == "target_obs_vy"]
    np.testing.assert_array_equal(sel.value.to_numpy().reshape(r, m), res.target_obs_components[:, :, 1, 1])
    sel = df[df.quantity == "leader_obs_ax"]
    np.testing.assert_array_equal(sel.value.to_numpy().reshape(r, m), res.leader_obs_components[:, :, 2, 0])
    assert "target_obs_x" in set(res.to_dataframe().quantity.cat.categories)
    assert isinstance(df, pd.DataFrame)
    ds = res.to_xarray()
    assert isinstance(ds, xr.Dataset)
    assert ds["leader_obs_components"].dims == ("time", "agent", "component")
    assert np.isnan(ds["target_obs_components"].sel(agent=0)).all()
    np.testing.assert_array_equal(ds["target_obs_components"].sel(agent=3, component="vx").values,
                                  res.target_obs_components[:, 2, 1, 0])
    with pytest.raises(ValueError, match="observer_components: true"):
        old.to_dataframe(["target_obs_x"])
    assert "target_obs_components" not in old.to_xarray()


def test_component_figure_at_scale_draws_a_band_and_says_so():
    from ti_encircle.features.observer_components.figures import plot_observer_components

    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 2.0, 50)
    comp = rng.normal(size=(50, 300, 3, 2)) * np.exp(-t)[:, None, None, None]
    fig = plot_observer_components(t, comp, "Target observer (9)", r"\phi - x_T", bound=5.0, columns=1)
    title = fig._suptitle.get_text()
    assert "300 followers: min-max band, median and 5 drawn" in title
    assert "beyond the time axis" in title
    axes = fig.get_axes()
    assert len(axes) == 6
    for ax in axes:
        assert ax.get_ylabel() and len(ax.get_lines()) == 5 + 1 + 1  # drawn, median, zero line
    assert all(ax.get_xlabel() for ax in axes[-2:])
    with pytest.raises(ValueError, match=r"\(T, M, 3, 2\)"):
        plot_observer_components(t, comp[:, :, :2], "x")


def test_memory_estimate_counts_the_components():
    from ti_encircle.problem.memory import estimate_memory

    kw = dict(n_steps=30000, record_interval=10)
    off = estimate_memory(10**5, "ring", **kw)
    on = estimate_memory(10**5, "ring", **kw, observer_components=True)
    extra = on.parts["records"] - off.parts["records"]
    assert extra == pytest.approx(1.25 * off.n_records * 12 * 10**5 * 8)


def test_the_key_is_checked(configs_dir):
    from ti_encircle.config import load_config
    from ti_encircle.errors import ConfigError

    with pytest.raises(ConfigError, match="output.observer_components"):
        load_config(configs_dir / "paper.yaml", overrides=["output.observer_components=[1]"])


def test_cli_run_of_the_paper_writes_the_component_figures_in_every_format(tmp_path, configs_dir):
    from ti_encircle.cli.main import main

    out = tmp_path / "paper"
    assert main(["run", str(configs_dir / "paper.yaml"), "--out", str(out), "--quiet",
                 "--set", "integration.t_final=0.3", "--format", "pdf,svg", "--dpi", "90"]) == 0
    for stem in ("target_observer_components", "leader_observer_components", "target_observer_errors"):
        assert (out / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"
        assert b"<svg" in (out / f"{stem}.svg").read_bytes()[:2000]
        assert not (out / f"{stem}.png").exists()
    with np.load(out / "timeseries.npz") as ts:
        assert ts["target_obs_components"].shape == ts["leader_obs_components"].shape == (31, 4, 3, 2)
