"""Saved runs loaded back: every array, the statistics and the summary; format checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

import ti_encircle
from ti_encircle.cli.main import main
from ti_encircle.results.single import SimulationResult
from ti_encircle.results.fields import FORMAT_VERSION
from ti_encircle.errors import ResultsFormatError

SHORT = ["integration.t_final=1.0", "integration.dt=1e-3", "integration.record_interval=10"]
ENSEMBLE = "ensemble={size: 3, seed: 2, perturb: {observer_error: [0.01, 10.0], follower_offset: 0.3}}"


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_load_round_trips_every_array_and_the_summary(tmp_path, paper_runs, scheme):
    res = paper_runs("paper.yaml", *SHORT, f"integration.scheme={scheme}")
    res.save(tmp_path, figures=False)
    back = ti_encircle.load(tmp_path)
    assert isinstance(back, SimulationResult)
    for name, arr in res.arrays().items():
        np.testing.assert_array_equal(getattr(back, name), arr, err_msg=name)
        assert getattr(back, name).dtype == arr.dtype and getattr(back, name).shape == arr.shape
    assert back.stats == res.stats
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert back.summary == saved and saved["format_version"] == FORMAT_VERSION
    # the summary recomputed from the loaded arrays is the saved one
    again = dict(SimulationResult.summary.func(back))
    assert {k for k in saved if saved[k] != again[k]} <= {"versions"}
    assert back.config.to_dict() == res.config.to_dict()
    assert back.topology.n_edges == res.topology.n_edges
    np.testing.assert_array_equal(back.topology.pinned, res.topology.pinned)
    # metrics and plots work on it
    np.testing.assert_array_equal(back.formation["distance_error"], res.formation["distance_error"])
    assert set(back.plot()) == set(res.plot())
    assert SimulationResult.load(tmp_path).n_followers == 4


def test_load_an_ensemble(tmp_path, configs_dir):
    res = ti_encircle.simulate(configs_dir / "paper.yaml", [ENSEMBLE, *SHORT])
    res.save(tmp_path, figures=False)
    back = ti_encircle.load(tmp_path)
    assert type(back).__name__ == "EnsembleResult" and back.size == 3
    for name in ("t", "target", "agents", "u", "s", "target_obs_error", "leader_obs_error", "final_state"):
        np.testing.assert_array_equal(getattr(back, name), getattr(res, name), err_msg=name)
    for k, v in res.stats.items():
        np.testing.assert_array_equal(back.stats[k], v, err_msg=k)
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert back.summary == saved
    again = type(back).summary.func(back)
    assert {k for k in saved if saved[k] != again[k]} <= {"versions"}
    with pytest.raises(ResultsFormatError, match="ensemble"):
        SimulationResult.load(tmp_path)


def test_a_folder_saved_before_format_numbers_loads(tmp_path, paper_runs):
    res = paper_runs("paper.yaml", *SHORT)
    res.save(tmp_path, figures=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    del summary["format_version"]
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    with np.load(tmp_path / "timeseries.npz") as data:  # format 0 had no stats.* entries
        np.savez_compressed(tmp_path / "timeseries.npz", **{k: data[k] for k in data.files
                                                             if not k.startswith("stats.")})
    back = ti_encircle.load(tmp_path)
    assert back.stats == res.stats  # rebuilt from the summary, exactly
    assert back.settling_time == res.settling_time


def test_a_newer_format_is_refused_with_a_clear_message(tmp_path, paper_runs, capsys):
    paper_runs("paper.yaml", *SHORT).save(tmp_path, figures=False)
    summary = json.loads((tmp_path / "summary.json").read_text())
    summary["format_version"] = FORMAT_VERSION + 1
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ResultsFormatError, match=rf"format {FORMAT_VERSION + 1}.*reads formats 0 to "
                                                 rf"{FORMAT_VERSION}.*Upgrade"):
        ti_encircle.load(tmp_path)
    assert main(["animate", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "Upgrade ti_encircle" in err and "Traceback" not in err


def test_missing_and_broken_files(tmp_path, paper_runs):
    with pytest.raises(ResultsFormatError, match="no such run folder"):
        ti_encircle.load(tmp_path / "nope")
    with pytest.raises(ResultsFormatError, match="summary.json and timeseries.npz missing"):
        ti_encircle.load(tmp_path)
    paper_runs("paper.yaml", *SHORT).save(tmp_path, figures=False)
    (tmp_path / "timeseries.npz").write_bytes(b"not an archive")
    with pytest.raises(ResultsFormatError, match="not readable as a NumPy"):
        ti_encircle.load(tmp_path)
    (tmp_path / "summary.json").write_text("{")
    with pytest.raises(ResultsFormatError, match="not readable as JSON"):
        ti_encircle.load(tmp_path)


def test_short_repr_and_dir(paper_runs, configs_dir):
    res = paper_runs("paper.yaml", *SHORT)
    text = repr(res)
    assert len(text) < 300 and "4 followers" in text and "implicit" in text and "settled" in text  # auto resolved
    names = dir(ti_encircle)
    for name in ("simulate", "load_config", "load", "SimulationResult", "studies", "ConfigError"):
        assert name in names
    ens = ti_encircle.simulate(configs_dir / "paper.yaml", [ENSEMBLE, *SHORT])
    assert len(repr(ens)) < 300 and "3 members" in repr(ens)
