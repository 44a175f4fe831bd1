"""The time estimate (:mod:`ti_encircle.problem.estimate`): its step and record counts against a short
real run, how its formula responds to N, dt, t_final, the scheme and each feature, its
calibration files, and the refusal of a run estimated above the time limit (issue 29 item 3,
issue 32 item 5). Not a timed test: docs/estimate.md holds the measured ratios of estimate to run.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ti_encircle.problem import estimate as E
from ti_encircle.problem import time_limit as L
from ti_encircle.problem.calibration import default_calibration
from ti_encircle.cli.main import main
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "paper.yaml"
#: 3e13 steps (issue 32): a few records, so the memory estimate lets it through.
HUGE = ["integration.dt=1e-12", "integration.record_interval=1000000000000"]


@pytest.fixture(autouse=True)
def default_only(monkeypatch, tmp_path):
    """The shipped calibration and the default limit, whatever this machine has installed."""
    monkeypatch.delenv("TI_ENCIRCLE_CALIBRATION", raising=False)
    monkeypatch.delenv(L.ENV_MAX_HOURS, raising=False)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))


def _positive():
    """The shipped calibration with every per-feature cost made positive: the tests check the
    formula's response, whatever a measurement on a loaded machine found."""
    cal = default_calibration()
    for k, v in cal.coefficients.items():
        if k.endswith("_agent_step_s"):
            cal.coefficients[k] = max(v, 1e-8)
    return cal


CAL = _positive()


def est(over=(), scheme=None, **kw):
    return E.estimate_time(load_config(PAPER, list(over)), scheme=scheme, compiled=[],
                           calibration=CAL, **kw)


# ----------------------------------------------------------------------------- counts
@pytest.mark.parametrize("t_final, interval", [(0.05, 10), (0.055, 10), (0.05, 7)])
def test_steps_and_records_are_those_of_the_run(t_final, interval):
    from ti_encircle import simulate

    over = [f"integration.t_final={t_final}", f"integration.record_interval={interval}"]
    cfg = load_config(PAPER, over)
    res = simulate(cfg)
    e = E.estimate_time(cfg, res.topology, res.summary["scheme"])
    assert e.n_steps == res.summary["n_steps"] == round(t_final / 1e-3)
    assert e.n_records == len(res.t)
    assert e.scheme == res.summary["scheme"] == "implicit"
    assert e.total > 0 and e.parts["run"] > 0


def test_launch_thresholds_mirror_the_engine():
    from ti_encircle.backends.taichi import engine

    assert E.PER_STEP_MIN_AGENTS == engine.PER_STEP_MIN_AGENTS
    assert E.FUSED_CHUNK_AGENT_STEPS == engine.FUSED_CHUNK_AGENT_STEPS


# ----------------------------------------------------------------------------- the formula
def test_run_part_scales_with_steps():
    base = est(["integration.scheme=explicit"])
    longer = est(["integration.scheme=explicit", "integration.t_final=60"])
    finer = est(["integration.scheme=explicit", "integration.dt=5e-4"])
    assert longer.n_steps == finer.n_steps == 2 * base.n_steps
    for e in (longer, finer):
        assert e.parts["run"] == pytest.approx(2 * base.parts["run"], rel=0.02)
    assert finer.n_records == 2 * base.n_records - 1  # same record interval in steps
    assert longer.parts["compile"] == base.parts["compile"]


def test_run_part_grows_with_followers_and_edges():
    ring = ["integration.scheme=explicit", "followers.p0=null",
            "followers.init={distribution: uniform_box, seed: 0}", "observers.target={alpha: 1, beta: 1}",
            "observers.leader={gamma: 1, kappa: 1}"]
    r = {m: est(ring + [f"followers.count={m}"]).parts["run"] for m in (100, 1000, 2000)}
    assert r[100] < r[1000] < r[2000]
    assert 1.7 < r[2000] / r[1000] < 2.1  # linear in N once the per-step cost is small
    dense = est(ring + ["followers.count=100", "topology.kind=complete"]).parts["run"]
    assert dense > r[100]  # per nonzero of H


def test_scheme_and_launch():
    exp, imp = est(scheme="explicit"), est(scheme="implicit")
    assert (exp.scheme, imp.scheme) == ("explicit", "implicit")
    assert imp.parts["run"] > exp.parts["run"]  # the solve costs more than an explicit step
    assert est().scheme == "implicit"  # auto without the graph: planned as the dearer scheme
    big = ["integration.scheme=explicit", "followers.p0=null", "followers.count=200000",
           "followers.init={distribution: uniform_box, seed: 0}", "integration.t_final=0.01",
           "observers.target={alpha: 1, beta: 1}", "observers.leader={gamma: 1, kappa: 1}"]
    assert est(big).launch == "per_step"
    assert est(big + ["integration.launch=fused_loop"]).launch == "fused_loop"


FEATURES = {
    "proximity": ["vehicle={radius: 0.1}"],
    "avoidance": ["vehicle={radius: 0.1}", "safety={radius: 0.5, gain: 1.0}"],
    "maneuver": ["controller.omega=0.2"],
    "noise": ["communication={noise: {std: 0.01}}"],
    "delay": ["communication={delay: 0.01}"],
    "loss": ["communication={loss: {model: bernoulli, p: 0.1}}"],
    "dropout": ["communication={dropout: {rate: 0.1}}"],
    "switching": ["communication={switching: {kind: schedule, dwell: 1.0, graphs: [{kind: ring}, "
                  "{kind: path}]}}"],
}


@pytest.mark.parametrize("feature", sorted(FEATURES))
def test_each_feature_adds_its_cost(feature):
    plain = est(["integration.scheme=explicit"])
    with_it = est(["integration.scheme=explicit"] + FEATURES[feature])
    assert feature in with_it.features and not plain.features
    assert with_it.parts["run"] > plain.parts["run"]
    assert with_it.n_steps == plain.n_steps
    if feature == "avoidance":
        prox = est(["integration.scheme=explicit"] + FEATURES["proximity"])
        assert with_it.parts["run"] > prox.parts["run"]
    assert set(with_it.compile) != set(plain.compile)  # another kernel instance


def test_ensemble_costs_more_than_one_member_and_less_than_b_runs():
    one = est(["integration.scheme=explicit", "integration.dt=1e-4"])
    ens = est(["integration.scheme=explicit", "integration.dt=1e-4",
               "ensemble={size: 64, seed: 1, perturb: {observer_error: [0.01, 1.0]}}"])
    assert ens.batch == 64
    assert one.parts["run"] < ens.parts["run"] < 64 * one.parts["run"]
    fixed = default_calibration().coefficients["metrics_s"]
    assert ens.parts["recording"] - fixed == pytest.approx(64 * (one.parts["recording"] - fixed))


def test_compile_fresh_cached_loaded(monkeypatch):
    from ti_encircle.problem import compile_record

    cfg = load_config(PAPER, ["integration.scheme=explicit"])
    inst = E.kernel_instances("explicit", "fused_loop", "f64", ["observer_components"])
    assert inst == ["explicit-f64-observer_components"]  # the paper records the components
    assert E.kernel_instances("explicit", "per_step", "f64", []) == ["step-f64-plain"]
    monkeypatch.setattr(compile_record, "compiled_on_machine", lambda: {})
    fresh = E.estimate_time(cfg, compiled=[])
    monkeypatch.setattr(compile_record, "compiled_on_machine", lambda: {inst[0]: 3.0})
    cached = E.estimate_time(cfg, compiled=[])
    loaded = E.estimate_time(cfg, compiled=inst)
    assert fresh.compile == {inst[0]: "fresh"} and cached.compile == {inst[0]: "cached"}
    assert fresh.parts["compile"] > cached.parts["compile"] > loaded.parts["compile"] == 0.0


def test_compile_record_round_trip(monkeypatch, tmp_path):
    from ti_encircle.problem import compile_record

    monkeypatch.setenv("TI_OFFLINE_CACHE_FILE_PATH", str(tmp_path / "ticache"))
    assert compile_record.compiled_on_machine() == {}
    compile_record.record_compiled("implicit-f64-plain", 6.5)
    compile_record.record_compiled("implicit-f64-plain", 0.9)  # a later cache hit keeps 6.5
    assert compile_record.compiled_on_machine() == {"implicit-f64-plain": 6.5}
    monkeypatch.setenv("TI_OFFLINE_CACHE", "0")
    assert compile_record.instance_state(["implicit-f64-plain"], []) == {"implicit-f64-plain": "fresh"}


def test_startup_and_output_parts():
    bare, cli = est(), est(startup=True, output=True)
    assert bare.parts["startup"] == bare.parts["output"] == 0.0
    assert cli.parts["startup"] > 0 and cli.parts["output"] > 0
    assert cli.total > bare.total


def test_sweep_compiles_each_instance_once():
    cfgs = [load_config(PAPER, ["integration.scheme=explicit", f"integration.t_final={t}"])
            for t in (1, 2, 3)]
    total, ests = E.estimate_sweep(cfgs, compiled=[])
    assert ests[0].parts["compile"] > 0 and ests[1].parts["compile"] == ests[2].parts["compile"] == 0
    assert total == pytest.approx(sum(e.total for e in ests))


# ----------------------------------------------------------------------------- calibration
def test_calibration_file_overrides_and_bad_files(monkeypatch, tmp_path):
    from ti_encircle.problem.calibration import load_calibration

    f = tmp_path / "cal.json"
    f.write_text(json.dumps({"format": 1, "coefficients": {"explicit_agent_step_s": 1e-3}}))
    monkeypatch.setenv("TI_ENCIRCLE_CALIBRATION", str(f))
    cal = load_calibration()
    assert cal.source == str(f) and cal.coefficients["explicit_agent_step_s"] == 1e-3
    assert cal.coefficients["implicit_step_s"] == default_calibration().coefficients["implicit_step_s"]
    cfg = load_config(PAPER, ["integration.scheme=explicit"])
    slow = E.estimate_time(cfg, compiled=[])
    assert slow.calibration == str(f)
    monkeypatch.delenv("TI_ENCIRCLE_CALIBRATION")
    assert slow.parts["run"] > 100 * E.estimate_time(cfg, compiled=[]).parts["run"]
    for text in ("{not json", json.dumps({"coefficients": {"startup_s": -1}}), "[]"):
        f.write_text(text)
        monkeypatch.setenv("TI_ENCIRCLE_CALIBRATION", str(f))
        with pytest.raises(ConfigError, match="TI_ENCIRCLE_CALIBRATION"):
            load_calibration()


def test_default_calibration_is_complete():
    c = default_calibration().coefficients
    for f in E._FEATURES:
        assert f"{f}_agent_step_s" in c
    assert all(v >= 0 for v in c.values() if not isinstance(v, dict))


# ----------------------------------------------------------------------------- the refusal
def test_validate_prints_steps_and_estimate(capsys):
    assert main(["validate", str(PAPER)]) == 0
    out = capsys.readouterr().out
    assert "30,000 steps" in out and "estimated wall time" in out


@pytest.mark.parametrize("command", ["run", "validate"])
def test_huge_run_refused_before_anything_runs(command, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [command, str(PAPER)] + [a for o in HUGE for a in ("--set", o)]
    if command == "run":
        argv += ["--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "integration.dt:" in err and "30,000,000,000,000 steps" in err
    assert "--max-hours" in err and "limits.max_hours" in err and "24 h" in err
    assert "Traceback" not in err and not out.exists()


def test_limit_raised_by_option_config_and_environment(monkeypatch, capsys):
    huge = [a for o in HUGE for a in ("--set", o)]
    assert main(["validate", str(PAPER), *huge, "--max-hours", "1e9"]) == 0
    assert "30,000,000,000,000 steps" in capsys.readouterr().out
    assert main(["validate", str(PAPER), *huge, "--set", "limits.max_hours=1e9"]) == 0
    monkeypatch.setenv(L.ENV_MAX_HOURS, "1e9")
    assert main(["validate", str(PAPER), *huge]) == 0
    # ... and lowered: the paper scenario is refused under a limit of a tenth of a second
    monkeypatch.setenv(L.ENV_MAX_HOURS, "0.1s")
    assert main(["validate", str(PAPER)]) == 2
    assert L.ENV_MAX_HOURS in capsys.readouterr().err
    assert main(["validate", str(PAPER), "--max-hours", "1"]) == 0  # the option wins
    monkeypatch.setenv(L.ENV_MAX_HOURS, "soon")
    assert main(["validate", str(PAPER)]) == 2
    assert "TI_ENCIRCLE_MAX_HOURS: expected a number of hours" in capsys.readouterr().err


@pytest.mark.parametrize("bad", ["abc", "0", "-1", "inf", "nan"])
def test_bad_max_hours(bad, capsys):
    assert main(["validate", str(PAPER), "--max-hours", bad]) == 2
    assert "--max-hours" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="limits.max_hours"):
        load_config(PAPER, [f"limits.max_hours={bad}"])


def test_python_api_refuses():
    from ti_encircle import simulate

    with pytest.raises(ConfigError, match="estimated to take"):
        simulate(PAPER, overrides=HUGE)
    with L.limit_override(1e-9):
        with pytest.raises(ConfigError, match="--max-hours"):
            simulate(PAPER, overrides=["integration.t_final=0.01"])


def test_sweep_refused_before_anything_is_written(tmp_path, capsys):
    exp = tmp_path / "exp.yaml"
    exp.write_text(f"base:\n  config: {PAPER}\ncases:\n  - {{integration.dt: 1.0e-3}}\n"
                   "  - {integration.dt: 1.0e-12, integration.record_interval: 1000000000000}\n")
    out = tmp_path / "sweep"
    assert main(["sweep", str(exp), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "case 1 (integration.dt=1e-12" in err and "estimated to take" in err
    assert not out.exists()
    assert main(["validate", str(exp)]) == 2
    assert main(["validate", str(exp), "--max-hours", "1e9"]) == 0
    assert "estimated wall time" in capsys.readouterr().out


def test_refusal_names_the_key_to_change():
    e = est(["ensemble={size: 1000, seed: 1}", "integration.scheme=explicit"])
    with L.limit_override(1e-6):
        assert L.time_error(e).startswith("ensemble.size: this run is estimated to take")
        assert "a smaller ensemble.size" in L.time_error(e)
        assert L.time_error(est(HUGE)).startswith("integration.dt: ")
    assert L.time_error(est()) is None  # the paper scenario, under the default 24 h
