"""Batched ensembles: members advance together and each equals its own single run."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from ti_encircle import load_config, simulate
from ti_encircle.cli.main import main
from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.problem.batch import batch_problem
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology

ENSEMBLE = "ensemble={size: 6, seed: 2, perturb: {observer_error: [0.01, 1000.0], follower_offset: 0.5}}"
SHORT = ["integration.t_final=2.0", "integration.dt=1e-3", "integration.record_interval=20",
         "integration.scheme=explicit"]  # explicit Euler unless IMPLICIT says otherwise
#: the implicit scheme settles below the 1e-2 tolerance at dt = 1e-3 (explicit Euler's band does not)
IMPLICIT = [*SHORT, "integration.scheme=implicit"]


def test_each_member_equals_its_own_run(configs_dir):
    cfg = load_config(configs_dir / "paper.yaml", [ENSEMBLE, *SHORT])
    pb = batch_problem(build_problem(cfg, build_topology(cfg)), cfg.ensemble)
    assert pb.batch == 6 and len(set(np.round(pb.extra["observer_error"], 9))) == 6
    batch = Engine().run(pb)
    assert batch["agents"].shape == (6, len(pb.record_steps), 5, 6)
    for b in (0, 3, 5):
        one = replace(pb, batch=1, state0=pb.state0[b:b + 1], target0=pb.target0[b:b + 1],
                      params=pb.params[b:b + 1], leader_offset=pb.leader_offset[b:b + 1])
        alone = Engine().run(one)
        for key in ("agents", "u", "target_obs_error", "leader_obs_error", "final_state"):
            np.testing.assert_array_equal(batch[key][b], alone[key], err_msg=f"{key}, member {b}")
        assert int(batch["stats"]["substeps_max"][b]) == alone["stats"]["substeps_max"]
    # the members really differ: 1000 m observer errors need sub-steps, 1 cm ones do not
    assert batch["stats"]["substeps_max"].max() > 1


def test_summary_aggregates_the_members(configs_dir):
    res = simulate(configs_dir / "paper.yaml", overrides=[ENSEMBLE, *IMPLICIT])
    s = res.summary
    st = [m["settling_time"]["target_observer"] for m in s["members"]]
    settled = [v for v in st if v is not None]
    assert s["ensemble_size"] == 6 and len(s["members"]) == 6
    assert s["settling_time"]["target_observer"]["settled_fraction"] == len(settled) / 6
    assert s["settling_time"]["target_observer"]["max"] == max(settled)
    assert s["worst_final_distance_error"] == max(m["final"]["distance_error_max"] for m in s["members"])
    # the fixed-time property: errors spanning five decades settle within a few seconds
    assert max(settled) < 2.0
    assert set(res.plot()) == {"ensemble_observer_errors", "ensemble_settling", "ensemble_settling_vs_error"}


def test_ensemble_from_the_command_line(tmp_path, configs_dir, capsys):
    out = tmp_path / "ens"
    argv = ["run", str(configs_dir / "paper.yaml"), "--out", str(out), "--quiet",
            "--set", ENSEMBLE] + [a for kv in IMPLICIT for a in ("--set", kv)]
    assert main(argv) == 0
    assert "ensemble of 6 members" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ensemble_size"] == 6
    assert np.load(out / "timeseries.npz")["agents"].shape[0] == 6
    assert (out / "ensemble_observer_errors.png").stat().st_size > 1000
    assert main(argv + ["--backend", "numpy"]) == 2
    assert "ensemble needs backend taichi" in capsys.readouterr().err


@pytest.mark.parametrize("override,needle", [
    ("ensemble={size: 0}", "ensemble.size"),
    ("ensemble={size: 2, perturb: {observer_error: [5.0, 1.0]}}", "ensemble.perturb.observer_error"),
    ("ensemble={size: 2, perturb: {observer_eror: [1, 2]}}", "ensemble.perturb.observer_eror"),
])
def test_bad_ensemble_sections(override, needle, configs_dir):
    from ti_encircle.errors import ConfigError

    with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
        load_config(configs_dir / "paper.yaml", [override])


@pytest.mark.parametrize("solver", ["newton_cg", "gauss_seidel"])
def test_implicit_members_equal_their_own_runs(solver):
    """Each member keeps its own Newton-CG work space and over-relaxation factor: a ring of 48
    pinned once, where the Newton steps (newton_cg) or the omega cuts (gauss_seidel, which
    starts at 1.9) engage."""
    from test_implicit_solver import hard_ring

    raw = hard_ring(48, 1.0, implicit_omega=1.9, implicit_solver=solver)
    raw["ensemble"] = {"size": 4, "seed": 3, "perturb": {"observer_error": [0.1, 50.0]}}
    cfg = load_config(raw)
    pb = batch_problem(build_problem(cfg, build_topology(cfg)), cfg.ensemble)
    batch = Engine().run(pb)
    st = batch["stats"]
    if solver == "newton_cg":
        assert st["newton_total"].max() > 0 and len(set(st["newton_total"].tolist())) > 1
        assert st["omega_cuts"].max() == 0  # its sweeps after Newton starts run at omega = 1
    else:
        assert st["newton_total"].max() == 0 and st["omega_cuts"].max() >= 1
    for b in range(4):
        one = replace(pb, batch=1, state0=pb.state0[b:b + 1], target0=pb.target0[b:b + 1],
                      params=pb.params[b:b + 1], leader_offset=pb.leader_offset[b:b + 1])
        alone = Engine().run(one)
        for key in ("agents", "target_obs_error", "leader_obs_error", "final_state"):
            np.testing.assert_array_equal(batch[key][b], alone[key], err_msg=f"{key}, member {b}")
        for key in ("newton_total", "cg_total", "omega_final", "omega_cuts", "sweeps_total"):
            assert st[key][b] == alone["stats"][key], (key, b)


def test_settling_against_error_is_drawn_when_no_member_settles(tmp_path):
    """An ensemble whose leader observers settle in no member (0.6 s) still writes every figure:
    the settling-against-error figure leaves out what did not settle and says so (it used to fail
    on an all-NaN log axis, and the all-or-nothing save then wrote nothing)."""
    from ti_encircle import simulate

    res = simulate("configs/paper.yaml", ["integration.t_final=0.6",
                                          "ensemble={size: 3, seed: 1, perturb: {observer_error: "
                                          "[0.01, 1.0]}}"])
    figs = res.plot()
    title = figs["ensemble_settling_vs_error"].axes[0].get_title()
    assert "none settled: leader observer" in title
    res.save(tmp_path / "run")
    assert (tmp_path / "run" / "ensemble_settling_vs_error.png").is_file()
