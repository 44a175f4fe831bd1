"""A sweep resumed from a tampered, truncated or deleted ``results.json``: say so, rerun what
cannot be trusted, never a traceback."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import ti_encircle.simulation as simulation_module
from ti_encircle.cli.main import main
from ti_encircle.studies.trust import row_digest

from helpers import finished_sweep
from helpers import TINY as BASE_TINY
TINY = {**BASE_TINY, "integration.backend": "numpy", "integration.t_final": 0.5}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished three-case sweep (experiment file, output directory)."""
    return finished_sweep(tmp_path_factory.mktemp("sweep"), TINY, [4, 5, 6])


@pytest.fixture
def resume(finished, tmp_path, monkeypatch, capsys):
    """Copy the finished sweep, let the test edit it, resume: (runs, stderr, rows after)."""
    exp, src = finished
    out = tmp_path / "out"
    shutil.copytree(src, out)
    calls: list[int] = []
    real = simulation_module.simulate

    def counting(cfg, *a, **k):
        calls.append(cfg.followers.count)
        return real(cfg, *a, **k)

    monkeypatch.setattr(simulation_module, "simulate", counting)

    def go(edit):
        path = out / "results.json"
        edit(path)
        capsys.readouterr()
        rc = main(["sweep", str(exp), "--out", str(out), "--quiet", "--no-figures"])
        err = capsys.readouterr().err
        assert rc == 0 and "Traceback" not in err, err
        rows = json.loads(path.read_text())["rows"]
        assert [r["followers.count"] for r in rows] == [4, 5, 6]
        assert all(r["status"] == "ok" for r in rows)
        return calls, err, rows, out

    return go


def _edit_json(fn):
    def edit(path: Path):
        data = json.loads(path.read_text())
        fn(data)
        path.write_text(json.dumps(data))
    return edit


def test_untouched_results_are_all_kept(resume):
    calls, err, _, _ = resume(lambda p: None)
    assert calls == [] and "warning" not in err


def test_rows_null(resume):
    calls, err, _, _ = resume(_edit_json(lambda d: d.update(rows=None)))
    assert calls == [4, 5, 6]
    assert "warning: " in err and "'rows' is NoneType, not a list; every case runs again" in err


def test_a_list_as_case_key(resume):
    calls, err, _, _ = resume(_edit_json(lambda d: d["rows"][1].update(case_key=[1, 2])))
    assert calls == [5]
    assert "results.json rows[1]: case_key is list, not a case key" in err


def test_a_row_missing_metrics(resume):
    calls, err, _, _ = resume(_edit_json(lambda d: d["rows"][0].pop("lambda_min_H")))
    assert calls == [4]
    assert "rows[0] (case 0 (followers.count=4)): edited after it was written" in err


def test_a_metric_turned_into_a_string(resume):
    def edit(d):
        d["rows"][2]["final.distance_error_max"] = "0.1"
    calls, err, rows, _ = resume(_edit_json(edit))
    assert calls == [6] and "rows[2] (case 2" in err and "runs again" in err
    assert isinstance(rows[2]["final.distance_error_max"], float)


def test_rows_without_digests_are_not_trusted(resume):
    def edit(d):  # issue 32: a missing digest is a mismatch, whatever the row holds
        d.pop("row_digests")
        d["rows"][0]["lambda_min_H"] = 0.5
    calls, err, _, _ = resume(_edit_json(edit))
    assert calls == [4, 5, 6]
    assert err.count("it has no digest (row_digests)") == 3


def test_rows_with_consistent_digests_are_checked_by_their_contents(resume):
    def edit(d):
        d["rows"][0]["lambda_min_H"] = "abc"
        d["rows"][1].pop("settling_time.target_observer")
        d["rows"][2]["followers.count"] = 7  # a swept value that is not the case's
        d["row_digests"] = {r["case_key"]: row_digest(r) for r in d["rows"]}
    calls, err, _, _ = resume(_edit_json(edit))
    assert calls == [4, 5, 6]
    assert "lambda_min_H is 'abc', not a number or null" in err
    assert "settling_time.target_observer is missing, not a number or null" in err
    assert "followers.count is 7, the case has 6" in err


def test_an_edit_that_keeps_the_digest_consistent_is_trusted(resume):
    def edit(d):  # a tool that rewrote the row and its digest: consistent, so kept
        d["rows"][0]["error"] = None
        d["row_digests"][d["rows"][0]["case_key"]] = row_digest(d["rows"][0])
    calls, err, _, _ = resume(_edit_json(edit))
    assert calls == [] and "warning" not in err


def test_duplicate_rows_rerun_the_case(resume):
    calls, err, _, _ = resume(_edit_json(lambda d: d["rows"].append(dict(d["rows"][1]))))
    assert calls == [5] and "the case has two rows" in err


def test_truncated_results_json_is_kept_aside(resume):
    def edit(path: Path):
        text = path.read_text()
        path.write_text(text[: len(text) // 2])
    calls, err, _, out = resume(edit)
    assert calls == [4, 5, 6]
    assert "results.json is not valid JSON (truncated?); the file is kept as results.json.bad" in err
    assert (out / "results.json.bad").exists()


def test_deleted_results_json_is_said(resume):
    calls, err, _, _ = resume(lambda p: p.unlink())
    assert calls == [4, 5, 6]
    assert "results.json is missing (deleted?)" in err
