"""Sweeps as tables: studies.load_results, keep: timeseries (resumable, atomic), figure formats."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import ti_encircle
from ti_encircle import studies
from ti_encircle.cli.main import main
from ti_encircle.errors import ResultsFormatError

from helpers import PAPER, ROOT, TINY


def _write(tmp_path: Path, body: dict) -> Path:
    path = tmp_path / "exp.yaml"
    path.write_text(yaml.safe_dump({"base": {"config": str(PAPER), "overrides": dict(TINY)}, **body},
                                   sort_keys=False), encoding="utf-8")
    return path


def test_load_results_and_kept_timeseries(tmp_path, monkeypatch):
    pytest.importorskip("pandas")
    exp = _write(tmp_path, {"axes": {"followers.count": [4, 6]}, "keep": "timeseries"})
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out), "--quiet", "--format", "png,pdf,svg",
                 "--dpi", "80"]) == 0
    df = studies.load_results(out)
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert len(df) == 2 and list(df["followers.count"]) == [4, 6]
    assert list(df.columns) == json.loads((out / "results.json").read_text())["columns"]
    np.testing.assert_array_equal(df["lambda_min_H"].to_numpy(), [r["lambda_min_H"] for r in rows])
    assert df["settling_time.target_observer"].dtype.kind == "f"
    for stem in ("sweep_settling", "sweep_lambda_min"):
        for ext in ("png", "pdf", "svg"):
            assert (out / f"{stem}.{ext}").stat().st_size > 1000
    assert (out / "sweep_settling.pdf").read_bytes()[:4] == b"%PDF"
    assert b"<svg" in (out / "sweep_settling.svg").read_bytes()[:400]
    # every case's time series, named by its case key; the arrays are the case's run
    assert list(df["timeseries"]) == [f"timeseries/{k}.npz" for k in df["case_key"]]
    assert not [p for p in (out / "timeseries").iterdir() if p.suffix != ".npz"]  # no temp files
    kept = studies.load_case_timeseries(out, 1)
    assert kept["agents"].shape[1] == 7 and kept["target_obs_error"].shape[1] == 6
    cfg = ti_encircle.load_config(PAPER, {**TINY, "followers.count": 6})
    fresh = ti_encircle.simulate(cfg)
    np.testing.assert_array_equal(kept["agents"], fresh.agents)
    assert int(kept["stats.last_exceed_target"]) == fresh.stats["last_exceed_target"]
    assert studies.load_case_timeseries(out, rows[0]["case_key"])["t"].shape == fresh.t.shape
    # resumable: a rerun skips both; a lost file makes its case run again
    assert main(["sweep", str(exp), "--out", str(out), "--quiet"]) == 0
    (out / df["timeseries"][0]).unlink()
    import ti_encircle.simulation as sim

    calls = []
    real = sim.simulate
    monkeypatch.setattr(sim, "simulate", lambda c, *a, **k: calls.append(c.followers.count) or real(c, *a, **k))
    assert main(["sweep", str(exp), "--out", str(out), "--quiet", "--no-figures"]) == 0
    assert calls == [4] and (out / df["timeseries"][0]).is_file()


def test_timeseries_are_off_by_default_and_keep_is_checked(tmp_path, capsys):
    pytest.importorskip("pandas")
    exp = _write(tmp_path, {"axes": {"followers.count": [4]}})
    out = tmp_path / "out"
    assert main(["sweep", str(exp), "--out", str(out), "--quiet", "--no-figures"]) == 0
    assert not (out / "timeseries").exists() and "timeseries" not in studies.load_results(out)
    with pytest.raises(ResultsFormatError, match="keep: timeseries"):
        studies.load_case_timeseries(out, 0)
    bad = _write(tmp_path, {"axes": {"followers.count": [4]}, "keep": "trajectories"})
    assert main(["sweep", str(bad), "--out", str(tmp_path / "o2")]) == 2
    assert "keep" in capsys.readouterr().err


def test_load_results_refuses_a_folder_that_is_not_a_sweep(tmp_path):
    pytest.importorskip("pandas")
    with pytest.raises(ResultsFormatError, match="no sweep.json and results.json"):
        studies.load_results(tmp_path)


@pytest.mark.slow  # every figure of a run in two vector formats (tests/test_plotting.py keeps one figure's)
def test_run_writes_pdf_and_svg_and_bad_formats_exit_2(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(PAPER), "--out", str(out), "--quiet", "--format", "pdf,svg",
                 "--set", "integration.t_final=0.5", "--set", "integration.dt=1e-3"]) == 0
    for stem in ("trajectories", "target_observer_errors", "leader_observer_errors", "formation_errors"):
        assert (out / f"{stem}.pdf").read_bytes()[:4] == b"%PDF"
        assert b"<svg" in (out / f"{stem}.svg").read_bytes()[:400]
        assert not (out / f"{stem}.png").exists()
    capsys.readouterr()
    assert main(["run", str(PAPER), "--out", str(tmp_path / "x"), "--format", "png,jpg"]) == 2
    err = capsys.readouterr().err
    assert "'jpg' is not a figure format; choose from png, pdf, svg" in err
    assert not (tmp_path / "x").exists()  # refused before the run
    assert main(["run", str(PAPER), "--out", str(tmp_path / "x"), "--dpi", "0"]) == 2
    assert "--dpi 0" in capsys.readouterr().err
    assert main(["compare", "--followers", "4", "--topologies", "ring", "--format", "tiff",
                 "--out", str(tmp_path / "c")]) == 2
