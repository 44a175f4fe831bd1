"""The encirclement laws and the saturation (issue 30, first slice; docs/laws.md).

``controller.law: linear`` (linear consensus observers, a PD law) and ``vehicle.max_accel`` (the
input bounded in norm, the integral of (20) held while saturated): Taichi equals the NumPy
reference on a small ring in both launches (the paper's scenario is a cell of
tests/test_conformance.py, with the ensemble member and the refusals), the keys absent or at the
default are bit-identical, the linear baseline settles the paper's scenario, the bound holds, the
control metrics measure what they say, and bad values are refused by their YAML path.
"""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError
from ti_encircle.results.control_metrics import control_metrics

PAPER = "configs/paper.yaml"
SHORT = ["integration.t_final=0.2", "output.observer_components=false",
         "integration.scheme=explicit"]
KEYS = ("agents", "u", "target", "target_obs_error", "leader_obs_error")
#: a ring of 6 followers from a seeded random start, pinned at follower 1
RING = ["followers.count=6", "followers.p0=null",
        "followers.init={distribution: uniform_disk, radius: 6, seed: 3}",
        "controller.sigma=1.0"]
BOTH = ["controller.law=linear", "vehicle={max_accel: 0.8}"]


def _arrays(res):
    return {k: np.asarray(getattr(res, k)) for k in KEYS}


@pytest.mark.parametrize("launch", ["fused_loop", "per_step"])
def test_taichi_equals_numpy_on_a_ring_with_the_linear_law_saturated(launch):
    over = SHORT + RING + BOTH + [f"integration.launch={launch}"]
    ti_res = simulate(load_config(PAPER, over))
    np_res = simulate(load_config(PAPER, over + ["integration.backend=numpy"]))
    assert ti_res.summary["features"] == ["linear_law", "saturation"]
    assert ti_res.summary["control"]["time_saturated_s"] > 0.0  # the bound acted
    a, b = _arrays(ti_res), _arrays(np_res)
    for k in KEYS:
        np.testing.assert_allclose(a[k], b[k], rtol=0, atol=1e-9, err_msg=k)


def test_the_default_law_and_an_absent_max_accel_are_bit_identical():
    base = _arrays(simulate(load_config(PAPER, SHORT)))
    given = _arrays(simulate(load_config(PAPER, SHORT + ["controller.law=song2022",
                                                         "vehicle=null"])))
    for k in KEYS:
        np.testing.assert_array_equal(base[k], given[k], err_msg=k)


def test_a_vehicle_section_with_only_max_accel_measures_no_proximity():
    cfg = load_config(PAPER, SHORT + ["vehicle={max_accel: 3}"])
    from ti_encircle.features import registry

    assert [f.name for f in registry.config_features(cfg)] == ["saturation"]
    cfg = load_config(PAPER, SHORT + ["vehicle={radius: 0.1, max_accel: 3}"])
    assert [f.name for f in registry.config_features(cfg)] == ["proximity", "saturation"]


def test_saturation_bounds_the_input_and_holds_the_integral():
    u_max = 0.5
    off = simulate(load_config(PAPER, SHORT))
    on = simulate(load_config(PAPER, SHORT + [f"vehicle={{max_accel: {u_max}}}"]))
    assert np.hypot(off.u[..., 0], off.u[..., 1]).max() > 3 * u_max  # it would exceed the bound
    norm = np.hypot(on.u[..., 0], on.u[..., 1])
    assert norm.max() <= u_max * (1 + 1e-12)
    assert on.summary["peak_abs_u"] <= u_max * (1 + 1e-12)
    # the integral of (20) (state columns 18, 19; it starts at 0) is held while saturated: an
    # agent saturated at every sample ends with it at 0, as the unsaturated run's does not
    from ti_encircle.problem.build import INTEGRAL

    always = (norm >= u_max * (1 - 1e-9)).all(axis=0)
    assert always.any()
    np.testing.assert_array_equal(on.final_state[always, INTEGRAL:INTEGRAL + 2], 0.0)
    assert np.abs(off.final_state[always, INTEGRAL:INTEGRAL + 2]).max() > 0.0
    c = on.summary["control"]
    assert c["max_accel"] == u_max and c["time_saturated_s"] > 0.15


def test_the_linear_baseline_settles_the_paper_scenario():
    res = simulate(load_config(PAPER, ["output.observer_components=false",
                                       "controller.law=linear"]))
    st = res.summary["settling_time"]
    assert res.summary["scheme"] == "explicit"  # auto: the implicit scheme refuses the law
    assert st["target_observer"] is not None and st["leader_observer"] is not None
    assert st["formation"] is not None and st["formation"] < 25.0
    assert res.summary["control"]["success"] is True
    assert res.summary["final"]["distance_error_max"] < 0.05


def test_control_metrics_measure_what_they_say():
    t = np.arange(5) * 0.1
    u = np.zeros((5, 2, 2))
    u[:, 0, 0] = [0.0, 1.0, 1.0, -1.0, 0.0]  # agent 0 jumps: |du| = 1, 0, 2, 1
    u[:, 1, 1] = 2.0  # agent 1 constant at the bound
    m = control_metrics(t, u, 2.0, 3.0)
    assert m["tv_u_max"] == pytest.approx(4.0) and m["tv_u_mean"] == pytest.approx(2.0)
    assert m["peak_u_norm"] == 2.0 and m["time_saturated_s"] == pytest.approx(0.4)
    assert m["success"] is True and m["sample_interval_s"] == pytest.approx(0.1)
    none = control_metrics(t, u, None, None)
    assert none["time_saturated_s"] == 0.0 and none["success"] is False


@pytest.mark.parametrize("over,where", [
    (["controller.law=pid"], "controller.law"),
    (["vehicle={max_accel: 0}"], "vehicle.max_accel"),
    (["vehicle={max_accel: -2}"], "vehicle.max_accel"),
    (["controller.law=linear", "controller.linear={kp: -1}"], "controller.linear.kp"),
    (["controller.law=linear", "controller.linear={gain: 1}"], "controller.linear.gain"),
    (["controller.law=linear", "controller.linear={kp: 100}"], "controller.linear"),
    (["controller.linear={kp: 1}"], "controller.linear"),
    (["controller.law=linear", "controller.leader_feedforward=true"],
     "controller.leader_feedforward"),
])
def test_bad_values_are_refused_by_path(over, where):
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, over)
    assert where in str(err.value)


@pytest.mark.parametrize("over", [["controller.law=linear"], ["vehicle={max_accel: 1}"]])
def test_validate_and_run_refuse_the_implicit_scheme_alike(over, capsys):
    from ti_encircle.cli.main import main

    with pytest.raises(ConfigError) as run_err:
        simulate(load_config(PAPER, SHORT + over + ["integration.scheme=implicit"]))
    sets = [a for o in SHORT + over + ["integration.scheme=implicit"] for a in ("--set", o)]
    assert main(["validate", PAPER, *sets]) == 2
    err = capsys.readouterr().err
    assert str(run_err.value).splitlines()[-1].strip(" -") in err
    assert "explicit scheme only" in err


def test_control_metrics_in_chunks_equal_the_whole(monkeypatch):
    from ti_encircle.results import control_metrics as cm

    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.01, 0.02, 37))
    u = rng.normal(size=(37, 3, 2))
    whole = control_metrics(t, u, 1.2, None)
    norm = np.hypot(u[..., 0], u[..., 1])
    tv = np.hypot(*np.moveaxis(np.diff(u, axis=0), -1, 0)).sum(axis=0)
    sat = ((norm[:-1] >= 1.2 * (1 - 1e-9)) * np.diff(t)[:, None]).sum(axis=0)
    assert whole["tv_u_max"] == pytest.approx(tv.max()) and whole["peak_u_norm"] == norm.max()
    assert whole["time_saturated_s"] == pytest.approx(sat.max())
    monkeypatch.setattr(cm, "CHUNK_VALUES", 7)  # chunks of 2 samples
    chunked = cm.control_metrics(t, u, 1.2, None)
    for k in ("tv_u_max", "tv_u_mean", "time_saturated_s", "peak_u_norm"):
        assert chunked[k] == pytest.approx(whole[k], rel=1e-12), k


def test_an_ensemble_member_has_the_single_runs_control_block():
    over = SHORT + RING + BOTH
    single = simulate(load_config(PAPER, over))
    ens = simulate(load_config(PAPER, over + ["ensemble={size: 2, seed: 1}"]))
    np.testing.assert_array_equal(np.asarray(ens.u)[0], single.u)
    assert ens.summary["members"][0]["control"] == single.summary["control"]
    agg = ens.summary["control"]
    assert agg["success_fraction"] == 0.0  # 0.2 s: nothing settles
    assert agg["tv_u_max"]["max"] >= single.summary["control"]["tv_u_max"]


def test_the_sub_step_rule_reads_the_linear_observers_stiffness():
    # k dt lambda_max(H) = 600 x 1e-3 x 4.34 > 2: explicit Euler diverges in one step of dt; the
    # rule takes ceil(dt k max_i sum_j |H_ij| / limit) = ceil(1e-3 x 600 x 5 / 0.5) = 6 sub-steps
    over = SHORT + ["controller.law=linear", "controller.linear={observer_gain: 600, "
                    "leader_observer_gain: 600}"]
    ti_res = simulate(load_config(PAPER, over))
    np_res = simulate(load_config(PAPER, over + ["integration.backend=numpy"]))
    assert ti_res.summary["substeps"]["max"] == np_res.summary["substeps"]["max"] == 6
    assert ti_res.summary["substeps"]["total"] == np_res.summary["substeps"]["total"]
    a, b = _arrays(ti_res), _arrays(np_res)
    for k in KEYS:
        np.testing.assert_allclose(a[k], b[k], rtol=0, atol=1e-9, err_msg=k)
    assert np.isfinite(a["target_obs_error"]).all() and a["target_obs_error"][-1].max() < 1e-6
