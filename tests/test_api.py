"""The Python API for studies: ``ti_encircle.sweep`` and ``ti_encircle.compare`` do what the
commands do and return result objects (tables in tests/test_tables.py, which needs pandas)."""

from __future__ import annotations

import json

import pytest

import ti_encircle
from ti_encircle.errors import ConfigError

from helpers import PAPER, TINY


def _experiment(**extra):
    return {"base": {"config": str(PAPER), "overrides": dict(TINY)},
            "axes": {"followers.count": [3, 4]}, **extra}


def test_sweep_from_a_dict_runs_every_case_writes_the_folder_and_resumes(tmp_path):
    res = ti_encircle.sweep(_experiment(), tmp_path / "sw", figures=False)
    assert res.ran == 2 and res.skipped == 0 and not res.failed
    assert [r["followers.count"] for r in res.rows] == [3, 4]
    assert all(r["status"] == "ok" for r in res.rows)
    saved = json.loads((tmp_path / "sw" / "results.json").read_text())
    assert [r["case_key"] for r in saved["rows"]] == [r["case_key"] for r in res.rows]
    assert set(res.plot()) >= {"sweep_settling"}
    again = ti_encircle.sweep(_experiment(), tmp_path / "sw", figures=False)
    assert again.ran == 0 and again.skipped == 2
    assert "2 cases" in repr(again)


def test_sweep_overrides_apply_to_every_case_and_a_swept_key_is_refused(tmp_path):
    res = ti_encircle.sweep(_experiment(), tmp_path / "a", figures=False,
                            overrides={"integration.t_final": 0.5})
    assert [(r["n_steps"], r["final_time"]) for r in res.rows] == [(50, 0.5), (50, 0.5)]
    with pytest.raises(ConfigError, match="followers.count: the experiment sweeps"):
        ti_encircle.sweep(_experiment(), tmp_path / "b", overrides=["followers.count=5"])


def test_sweep_refuses_an_invalid_case_before_running(tmp_path):
    bad = _experiment(axes={"controller.sigma": [1.0, -1.0]})
    with pytest.raises(ConfigError, match="controller.sigma"):
        ti_encircle.sweep(bad, tmp_path / "c")
    assert not (tmp_path / "c" / "results.json").exists()


def test_compare_returns_the_table_and_figures_and_writes_only_when_asked(tmp_path):
    cmp = ti_encircle.compare("ring,path", followers=4, overrides={
        "integration.t_final": 1.0, "integration.dt": 1e-2, "integration.scheme": "implicit"})
    assert sorted(cmp.order) == ["path", "ring"]
    assert "ring" in cmp.table_text and "path" in cmp.table_text
    assert set(cmp.plot()) == {"compare_observer_errors", "compare_settling"}
    assert "CompareResult 2 runs" in repr(cmp)
    out = tmp_path / "cmp"
    ti_encircle.compare("ring", followers=4, out=out, figures=False,
                        overrides=["integration.t_final=0.5", "integration.dt=1e-2",
                                   "integration.scheme=implicit"])
    assert (out / "compare.csv").is_file() and (out / "compare.json").is_file()
