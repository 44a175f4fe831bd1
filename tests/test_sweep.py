"""``ti-encircle sweep``: the cases, the rows, resuming, interrupts, refusals and bad files."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import yaml

import ti_encircle.simulation as simulation_module
from ti_encircle.studies import sweep
from ti_encircle.cli.main import main
from ti_encircle.errors import ConfigError
from ti_encircle.plots.sweep import group_rows

from helpers import PAPER, ROOT, TINY


def _write(tmp_path: Path, name: str, body: dict) -> Path:
    body = {"base": {"config": str(PAPER), "overrides": dict(TINY)}, **body}
    path = tmp_path / name
    path.write_text(yaml.safe_dump(body, sort_keys=False), encoding="utf-8")
    return path


def _rows(out: Path) -> list[dict]:
    return json.loads((out / "results.json").read_text())["rows"]


def _csv_rows(out: Path) -> list[dict]:
    with open(out / "results.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture
def counting(monkeypatch):
    """Count the simulate calls of a sweep (and optionally interrupt the n-th)."""
    real = simulation_module.simulate
    calls: list = []
    state = {"interrupt_at": None}

    def fake(cfg, *a, **k):
        calls.append(cfg.followers.count)
        if state["interrupt_at"] == len(calls):
            raise KeyboardInterrupt
        return real(cfg, *a, **k)

    monkeypatch.setattr(simulation_module, "simulate", fake)
    return calls, state


def test_axes_product_rows_csv_and_figures(tmp_path, capsys):
    exp = _write(tmp_path, "grid.yaml", {"axes": {"topology.kind": ["ring", "path"],
                                                  "followers.count": [4, 6]}})
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out)]) == 0
    rows = _rows(out)
    assert [(r["topology.kind"], r["followers.count"]) for r in rows] == [
        ("ring", 4), ("ring", 6), ("path", 4), ("path", 6)]
    for r in rows:
        assert r["status"] == "ok" and r["seed"] is None and r["n_followers"] == r["followers.count"]
        for col in ("settling_time.target_observer", "settling_time.leader_observer",
                    "final.distance_error_max", "lambda_min_H", "lambda_max_H", "T1_max", "T2_max",
                    "wall_time.run_s", "wall_time.compile_s", "wall_time.total_s", "case_key"):
            assert col in r
        assert "config" not in r and "versions.numpy" not in r
    assert rows[0]["summary.topology.kind"] == "ring"  # a summary metric named like a swept key
    assert len({r["case_key"] for r in rows}) == 4
    # the CSV holds the same rows and columns
    crow = _csv_rows(out)
    assert [c["case_key"] for c in crow] == [r["case_key"] for r in rows]
    assert float(crow[1]["lambda_min_H"]) == pytest.approx(rows[1]["lambda_min_H"], rel=1e-15)
    # the case_key is the hash of the resolved config
    cases = sweep.build_cases(sweep.load_experiment(exp), exp)
    assert [c.key for c in cases] == [r["case_key"] for r in rows]
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["experiment_key"] == sweep.experiment_key(cases) and manifest["n_cases"] == 4
    for stem in sweep.FIGURE_STEMS:  # followers.count swept: the four figures against M
        assert (out / f"{stem}.png").stat().st_size > 1000
    text = capsys.readouterr()
    assert "ran 4, skipped 0" in text.out and "[4/4] case 3" in text.err
    # results.md: a header, a rule and one line per run, in case order, with its numbers
    md = (out / "results.md").read_text().splitlines()
    assert md[0].startswith("| topology.kind | followers.count | λmin(H) |") and len(md) == 2 + 4
    assert md[4].startswith("| path | 4 | ") and f"{rows[2]['lambda_min_H']:.3g}" in md[4]


def test_whole_section_axis_values_get_short_labels(tmp_path):
    """An axis over whole topology sections, then a deeper key: the rows keep the values as
    given (no later override writes into them) and the legends name them by their leaves."""
    exp = _write(tmp_path, "topo.yaml", {"axes": {
        "topology": [{"kind": "ring"}, {"kind": "watts_strogatz", "params": {"seed": 1}}],
        "topology.pinned": [[1], {"evenly_spaced": "sqrt"}], "followers.count": [4]}})
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert [r["topology"] for r in rows] == [{"kind": "ring"}] * 2 + [
        {"kind": "watts_strogatz", "params": {"seed": 1}}] * 2
    assert rows[1]["summary.topology.pinned"] == [1, 3]  # round(sqrt(4)) = 2 evenly spaced
    labels = list(group_rows(rows, ["topology", "topology.pinned"]))
    assert labels == ["ring, pinned=[1]", "ring, pinned=evenly_spaced=sqrt",
                      "watts_strogatz seed=1, pinned=[1]", "watts_strogatz seed=1, pinned=evenly_spaced=sqrt"]


def test_cases_list_with_seeds_and_quiet(tmp_path, capsys, counting):
    calls, _ = counting
    exp = _write(tmp_path, "cases.yaml", {
        "cases": [{"followers.count": 4}, {"followers.count": 5, "topology.kind": "path"}],
        "repeat": {"seeds": [0, 3], "keys": ["followers.init.seed"]}})
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 0
    rows = _rows(out)
    assert [(r["followers.count"], r.get("topology.kind"), r["seed"]) for r in rows] == [
        (4, None, 0), (4, None, 3), (5, "path", 0), (5, "path", 3)]
    assert calls == [4, 4, 5, 5]
    # the seed reached the config: the two seeds of a case start elsewhere, so differ
    assert rows[0]["case_key"] != rows[1]["case_key"]
    assert rows[0]["min_inter_agent_distance"] != rows[1]["min_inter_agent_distance"]
    # followers.count is among the cases' keys: the four figures against M
    assert all((out / f"{stem}.png").exists() for stem in sweep.FIGURE_STEMS)
    err = capsys.readouterr().err
    assert "case 0" not in err and "sweep:" not in err  # --quiet: no bar, no per-case lines
    # with repeats, each group still draws its bound dashed beside its solid median line
    fig = sweep.sweep_figures(rows, ["followers.count", "topology.kind"])["sweep_settling"]
    for ax in fig.axes:
        styles = [ln.get_linestyle() for ln in ax.lines if ln.get_marker() in ("o", "s")]
        assert styles.count("--") == 2 and styles.count("-") == 2, styles


def test_settling_figure_against_a_non_count_axis(tmp_path):
    exp = _write(tmp_path, "pin.yaml", {"axes": {"controller.sigma": [1.0, 2.0]}})
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 0
    assert (out / "sweep_settling.png").exists()
    assert not (out / "sweep_lambda_min.png").exists()
    assert [r["controller.sigma"] for r in _rows(out)] == [1.0, 2.0]


def test_resume_runs_only_the_missing_case(tmp_path, counting, capsys):
    calls, _ = counting
    exp = _write(tmp_path, "e.yaml", {"axes": {"followers.count": [4, 5, 6]}})
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 0
    assert calls == [4, 5, 6]
    first = _rows(out)
    # rerun with everything finished: nothing runs, the files stay
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 0
    assert calls == [4, 5, 6] and _rows(out) == first
    # drop the middle case's record (and shuffle the rest): only that case runs again
    data = json.loads((out / "results.json").read_text())
    data["rows"] = [data["rows"][2], data["rows"][0]]
    (out / "results.json").write_text(json.dumps(data))
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 0
    assert calls == [4, 5, 6, 5]
    again = _rows(out)
    assert [r["followers.count"] for r in again] == [4, 5, 6]
    assert [r["case_key"] for r in again] == [r["case_key"] for r in first]
    assert again[0] == first[0] and again[2] == first[2]
    assert [int(c["followers.count"]) for c in _csv_rows(out)] == [4, 5, 6]
    assert "ran 1, skipped 2" in capsys.readouterr().out


def test_interrupt_keeps_the_finished_cases(tmp_path, counting, capsys):
    calls, state = counting
    state["interrupt_at"] = 3
    exp = _write(tmp_path, "e.yaml", {"axes": {"followers.count": [4, 5, 6, 7]}})
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 130
    assert "interrupted; 2 of 4 cases are saved" in capsys.readouterr().err
    rows = _rows(out)  # valid JSON with the first two rows
    assert [r["followers.count"] for r in rows] == [4, 5]
    assert [int(c["followers.count"]) for c in _csv_rows(out)] == [4, 5]
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    # resuming runs the other two
    state["interrupt_at"] = None
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 0
    assert calls == [4, 5, 6, 6, 7]
    assert [r["followers.count"] for r in _rows(out)] == [4, 5, 6, 7]


def test_other_experiment_refused_without_force(tmp_path, counting, capsys):
    calls, _ = counting
    a = _write(tmp_path, "a.yaml", {"axes": {"followers.count": [4]}})
    b = _write(tmp_path, "b.yaml", {"axes": {"followers.count": [5]}})
    out = tmp_path / "out"
    assert main(["sweep", str(a), "--out", str(out), "--quiet", "--no-figures"]) == 0
    capsys.readouterr()
    assert main(["sweep", str(b), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "different experiment" in err and "--force" in err and "Traceback" not in err
    assert [r["followers.count"] for r in _rows(out)] == [4] and calls == [4]
    assert main(["sweep", str(b), "--out", str(out), "--quiet", "--force"]) == 0
    assert [r["followers.count"] for r in _rows(out)] == [5] and calls == [4, 5]
    # a directory with files that are not a sweep's is refused too, and --force keeps them
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["sweep", str(a), "--out", str(other), "--quiet"]) == 2
    assert "no sweep manifest" in capsys.readouterr().err
    assert main(["sweep", str(a), "--out", str(other), "--quiet", "--force", "--no-figures"]) == 0
    assert (other / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("body, needles", [
    ({"axes": {"followers.count": [4]}, "repeats": {"seeds": [1]}},
     ["repeats: unknown key", "did you mean 'repeat'"]),
    ({"axes": {"followers.count": [4]}, "cases": [{"followers.count": 4}]},
     ["exactly one of axes", "not both"]),
    ({}, ["exactly one of axes"]),
    ({"axes": {"followers.count": [4, 0, 6], "controller.sigma": [1.0]}},
     ["case 1 (followers.count=0, controller.sigma=1.0): followers.count: must be >= 1"]),
    ({"cases": [{"followers.count": 4}, {"topology.kind": "hexagon"}]},
     ["case 1 (topology.kind=hexagon): topology.kind: unknown topology kind 'hexagon'"]),
    ({"cases": [{"followers.count": 4}, {"followers.count": 4}]},
     ["case 1 (followers.count=4): the same resolved configuration as case 0"]),
    ({"axes": {"followers.count": [4]}, "repeat": {"seeds": [0], "keys": ["followers.count"]}},
     ["repeat.keys[0]: followers.count is also swept"]),
    ({"axes": {"followers.count": [4, 5]}, "repeat": {"seeds": [0, 1], "keys": ["followers.seed"]}},
     ["case 0 (followers.count=4, seed=0); case 2 (followers.count=5, seed=0): followers.seed: "
      "unknown key"]),
    ({"axes": {"followers.count": [4, 5]},
      "base": {"config": str(PAPER), "overrides": {**TINY, "controller.sigma": -1.0}}},
     ["every case: controller.sigma: must be > 0"]),
])
def test_bad_experiment_files(tmp_path, capsys, counting, body, needles):
    calls, _ = counting
    exp = _write(tmp_path, "bad.yaml", body)
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    for needle in needles:
        assert needle in err, err
    assert "Traceback" not in err
    assert calls == [] and not out.exists()  # nothing ran, nothing written


def test_missing_base_config_is_named(tmp_path, capsys):
    exp = tmp_path / "e.yaml"
    exp.write_text(yaml.safe_dump({"base": {"config": "nope.yaml"}, "axes": {"followers.count": [4]}}))
    assert main(["sweep", str(exp), "--out", str(tmp_path / "o")]) == 2
    assert "base.config: file not found" in capsys.readouterr().err


def test_example_experiment_is_valid():
    path = ROOT / "experiments" / "scaling_small.yaml"
    exp = sweep.load_experiment(path)
    cases = sweep.build_cases(exp, path)
    assert len(cases) == 8
    for c in cases:
        # scheme auto (from configs/paper.yaml): implicit at this step (tests/test_examples.py runs them)
        assert c.config.integration.scheme == "auto" and c.config.integration.dt == 1e-2
        assert c.config.integration.t_final == 40.0
    assert {(c.config.topology.kind, c.config.followers.count) for c in cases} == {
        (k, m) for k in ("ring", "path") for m in (4, 8, 16, 32)}


def test_load_experiment_errors_are_config_errors(tmp_path):
    exp = _write(tmp_path, "x.yaml", {"axes": {"followers.count": []}})
    with pytest.raises(ConfigError, match=r"axes.followers.count: empty list"):
        sweep.load_experiment(exp)
