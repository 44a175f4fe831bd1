"""The small things a new user meets first (issue 29): ``run`` on an experiment file, ``sweep
--set``, the bench's default folder and table, the animation's title, a close approach without a
``vehicle`` section."""

from __future__ import annotations

import json

import yaml

from ti_encircle.cli.main import build_parser, main

from helpers import PAPER, ROOT, TINY

SHORT = ["--set", "integration.t_final=0.5", "--set", "integration.record_interval=5", "--quiet"]


def test_run_on_an_experiment_file_says_to_use_sweep(capsys):
    assert main(["run", str(ROOT / "experiments" / "scaling_small.yaml")]) == 2
    err = capsys.readouterr().err
    assert "this is an experiment" in err and "ti-encircle sweep" in err
    assert err.count("\n  - ") == 1  # one line, not the scenario schema's errors


def test_sweep_and_validate_take_set_for_every_case(tmp_path, capsys):
    exp = tmp_path / "exp.yaml"
    exp.write_text(yaml.safe_dump({"base": {"config": str(PAPER), "overrides": dict(TINY)},
                                   "axes": {"followers.count": [3, 4]}}))
    assert main(["validate", str(exp), "--set", "integration.t_final=0.5"]) == 0
    assert main(["sweep", str(exp), "--out", str(tmp_path / "o"), "--no-figures", "--quiet",
                 "--set", "integration.t_final=0.5"]) == 0
    rows = json.loads((tmp_path / "o" / "results.json").read_text())["rows"]
    assert [r["n_steps"] for r in rows] == [50, 50]
    capsys.readouterr()
    assert main(["sweep", str(exp), "--out", str(tmp_path / "p"), "--set", "followers.count=5"]) == 2
    assert "--set followers.count: the experiment sweeps" in capsys.readouterr().err
    assert main(["sweep", str(exp), "--out", str(tmp_path / "q"), "--set", "nokey"]) == 2
    assert "has no '='" in capsys.readouterr().err
    assert not (tmp_path / "p").exists() and not (tmp_path / "q").exists()


def test_bench_writes_under_out_and_prints_no_empty_exponent_line():
    from ti_encircle.bench.engine import markdown_table

    args = build_parser().parse_args(["bench"])
    assert args.out == "out/bench"
    report = {"machine": {"cpu": "x", "cores": 2, "taichi": "1.7.4", "numpy": "2", "python": "3.11"},
              "copy_bandwidth_gb_s": 1.0, "repeat": 1, "cases": [], "exponents": {"ring": None}}
    assert "Exponent" not in markdown_table(report)
    report["exponents"] = {"ring": 1.02, "path": None}
    assert "Exponent of time per step against N (M >= 1,000): ring 1.02\n" in markdown_table(report)


def test_the_animation_title_names_the_scheme_that_ran(paper_runs):
    from ti_encircle.plots.animation import RunView

    res = paper_runs("paper.yaml", "integration.t_final=0.5")
    assert res.config.integration.scheme == "auto"
    # the title says what the scheme is (issue 27): "continuous-time limit (implicit, dt = ...)"
    assert RunView.of(res).title.endswith(", " + res.scheme_label) and res.scheme in res.scheme_label


def test_a_close_approach_is_flagged_without_a_vehicle_section(paper_runs):
    """The paper scenario brings followers 1 and 4 within 0.111 m at t = 3.2 s: below two radii
    of a small quadrotor, said in the summary's warnings even though proximity is not measured."""
    res = paper_runs("paper.yaml", "integration.t_final=4")
    (w,) = [w for w in res.summary["warnings"] if "came within" in w]
    assert "agents 1 and 4 came within 0.111 m" in w and "vehicle section" in w
    far = paper_runs("paper.yaml", "integration.t_final=1")  # not yet close by 1 s
    assert not [w for w in far.summary["warnings"] if "came within" in w]


def test_validate_refuses_what_run_refuses(configs_dir, capsys):
    """A communication section under a scheme that refuses it: validate says so, as run does."""
    argv = [str(configs_dir / "paper.yaml"), "--set", "communication={noise: {std: 0.01}}",
            "--set", "integration.scheme=implicit", "--set", "integration.t_final=0.1"]
    assert main(["validate", *argv]) == 2
    said = capsys.readouterr().err
    assert main(["run", *argv, "--out", "/nonexistent-never-written", "--quiet"]) == 2
    assert "explicit and sampled schemes" in said and said.split("error: ")[1] == capsys.readouterr().err.split("error: ")[1]
