"""Nothing lost under hostile conditions (issue 32): one writer a folder, outputs all or nothing,
non-finite metrics as null, paths checked before the run."""

from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

import ti_encircle.simulation as simulation_module
from helpers import PAPER, ROOT, TINY
from ti_encircle.cli.main import main
from ti_encircle.errors import OutputError, TiEncircleError

LOCK_NAME = ".ti-encircle.lock"  # ti_encircle.results.locks.LOCK_NAME (imported in the tests, so that
#                                  each test of this file fails on its own without the module)

QUICK = {**TINY, "integration.backend": "numpy", "integration.t_final": 0.3}
#: Every follower drops out at once: λmin(H) (and more) is NaN.
ALL_DROP = {**TINY, "integration.backend": "numpy", "integration.scheme": "explicit",
            "integration.dt": 1e-3, "integration.t_final": 0.2, "integration.record_interval": 50,
            "communication": {"dropout": {"rate": 1000, "seed": 1}}}


def _experiment(d: Path, name: str, counts, overrides=QUICK) -> Path:
    exp = d / f"{name}.yaml"
    exp.write_text(yaml.safe_dump({"base": {"config": str(PAPER), "overrides": overrides},
                                   "axes": {"followers.count": list(counts)}}, sort_keys=False))
    return exp


def _no_run(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the run started although its output was refused")
    monkeypatch.setattr(simulation_module, "simulate", boom)


@pytest.fixture
def held(tmp_path):
    """Hold the lock of a folder as another process would (its own open file description)."""
    opened = []

    def hold(folder: Path, record: dict | None = None):
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder / LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o644)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps(record or {"command": "sweep other.yaml", "pid": 424242,
                                           "host": "elsewhere", "started": "2026-01-01T00:00:00+00:00"}).encode())
        opened.append(fd)
    yield hold
    for fd in opened:
        os.close(fd)


# ----------------------------------------------------------------------------- 1. locks
def test_a_locked_sweep_folder_is_refused_naming_the_holder(tmp_path, held, monkeypatch, capsys):
    exp = _experiment(tmp_path, "e", [4])
    out = tmp_path / "out"
    held(out)
    _no_run(monkeypatch)
    assert main(["sweep", str(exp), "--out", str(out), "--quiet", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "is in use by `ti-encircle sweep other.yaml` (pid 424242 on host elsewhere" in err
    assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]  # nothing read or written


@pytest.mark.parametrize("command", ["run", "compare"])
def test_run_and_compare_lock_their_out(tmp_path, held, monkeypatch, capsys, command):
    out = tmp_path / "out"
    held(out)
    _no_run(monkeypatch)
    argv = (["run", str(PAPER), "--out", str(out), "--backend", "numpy"] if command == "run" else
            ["compare", "--base", str(PAPER), "--topologies", "ring", "--out", str(out)])
    assert main(argv) == 2
    assert "is in use by" in capsys.readouterr().err


def test_a_stale_lock_is_taken_over(tmp_path):
    from ti_encircle.results.locks import FolderBusyError, folder_lock  # noqa: F401

    out = tmp_path / "out"
    out.mkdir()
    dead = {"command": "sweep e.yaml", "pid": 2**22 + 7, "host": "here", "started": "2020-01-01"}
    (out / LOCK_NAME).write_text(json.dumps(dead))  # left by a killed process: no lock held
    with folder_lock(out, "test") as lock:
        assert lock.previous == dead
        with folder_lock(out, "again"):  # re-entrant within the process
            pass
    with folder_lock(out, "later"):
        pass


def test_the_lock_of_a_process_is_released_when_it_is_killed(tmp_path):
    from ti_encircle.results.locks import FolderBusyError, folder_lock  # noqa: F401

    out = tmp_path / "out"
    code = ("import sys, time; from ti_encircle.results.locks import folder_lock\n"
            f"with folder_lock({str(out)!r}, 'child'):\n    print('held', flush=True); time.sleep(60)\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    try:
        assert child.stdout.readline().strip() == "held"
        with pytest.raises(FolderBusyError, match=r"in use by `ti-encircle child` \(pid \d+ on this host"):
            with folder_lock(out, "me"):
                pass
    finally:
        child.kill()
        child.wait()
    with folder_lock(out, "me"):  # kill -9 left the file; the lock went with the process
        pass


def test_a_run_folder_it_created_is_not_left_behind_when_refused(tmp_path):
    from ti_encircle.results.locks import FolderBusyError, folder_lock  # noqa: F401

    out = tmp_path / "new"
    with pytest.raises(RuntimeError):
        with folder_lock(out, "x"):
            raise RuntimeError("the run failed")
    assert not out.exists()


@pytest.mark.slow  # two processes of a few seconds each
def test_two_sweeps_racing_into_one_folder_lose_nothing(tmp_path):
    """Two different experiments started into one empty --out at once: one runs, the other is
    refused (the lock, or the other experiment's manifest); the folder holds the winner's rows."""
    out = tmp_path / "out"
    exps = [_experiment(tmp_path, "a", [4, 5]), _experiment(tmp_path, "b", [6, 7])]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    procs = [subprocess.Popen([sys.executable, "-m", "ti_encircle.cli", "sweep", str(e), "--out",
                               str(out), "--quiet", "--no-figures"], env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for e in exps]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in results)
    assert codes == [0, 2], results
    winner = [i for i, (rc, _) in enumerate(results) if rc == 0][0]
    loser_err = results[1 - winner][1]
    assert "Traceback" not in loser_err
    assert "is in use by `ti-encircle sweep" in loser_err or "different experiment" in loser_err
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert [r["followers.count"] for r in rows] == ([4, 5], [6, 7])[winner]
    assert json.loads((out / "sweep.json").read_text())["experiment_file"] == str(exps[winner])


# ----------------------------------------------------------------------------- 2. all or nothing
@pytest.fixture(scope="module")
def dropped():
    """A run whose every follower dropped out (λmin(H) NaN)."""
    from ti_encircle.config import load_config
    from ti_encircle.simulation import simulate

    return simulate(load_config(PAPER, ALL_DROP), progress=False)


def test_non_finite_metrics_are_written_as_null_with_a_warning(dropped, tmp_path):
    from ti_encircle import load
    from ti_encircle.results.files import NonFiniteWarning

    with pytest.warns(NonFiniteWarning, match="not a finite number"):
        dropped.save(tmp_path / "run", figures=False)
    text = (tmp_path / "run" / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    from ti_encircle.results.files import finite_json

    clean, found = finite_json(dropped.summary)
    assert found  # NaN somewhere in the summary ...
    assert json.loads(text) == json.loads(json.dumps(clean))  # ... written as null, the rest kept
    load(tmp_path / "run")  # and it loads back


def test_a_sweep_with_an_all_dropped_case_finishes_and_resumes(tmp_path, capsys):
    exp = _experiment(tmp_path, "e", [4, 5], ALL_DROP)
    out = tmp_path / "out"
    argv = ["sweep", str(exp), "--out", str(out), "--quiet", "--no-figures"]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "recorded as null" in err and "Traceback" not in err
    assert json.loads((out / "results.json").read_text())["n_rows"] == 2
    assert main(argv) == 0  # the resume trusts the rows (null is a value) and runs nothing
    assert "ran 0, skipped 2" in capsys.readouterr().out


@pytest.mark.parametrize("opts, match", [({"formats": ["exe"]}, "not a figure format"),
                                         ({"dpi": 1e9}, "--dpi"), ({"dpi": float("nan")}, "--dpi")])
def test_save_checks_formats_and_dpi_before_writing(dropped, tmp_path, opts, match):
    with pytest.raises(TiEncircleError, match=match):
        dropped.save(tmp_path / "run", **opts)
    assert not (tmp_path / "run").exists()


def test_a_failure_while_saving_leaves_the_folder_as_it_was(dropped, tmp_path, monkeypatch):
    import warnings

    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text('{"old": true}')
    import ti_encircle.plots.run as plots_run

    def full_disk(*a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(plots_run, "save_figures", full_disk)
    with warnings.catch_warnings(), pytest.raises(OSError, match="No space"):
        warnings.simplefilter("ignore")
        dropped.save(out)
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert json.loads((out / "summary.json").read_text()) == {"old": True}


# ----------------------------------------------------------------------------- output paths
def _paths(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "loop_a").symlink_to(tmp_path / "loop_b")
    (tmp_path / "loop_b").symlink_to(tmp_path / "loop_a")
    (tmp_path / "broken").symlink_to(tmp_path / "nowhere")
    return {"broken link": tmp_path / "broken", "link loop": tmp_path / "loop_a" / "x",
            "300-character name": tmp_path / ("n" * 300),
            "past PATH_MAX": tmp_path.joinpath(*(["d" * 200] * 25))}


@pytest.mark.parametrize("which", ["broken link", "link loop", "300-character name", "past PATH_MAX"])
def test_bad_output_paths_are_refused_before_the_run(tmp_path, monkeypatch, capsys, which):
    out = _paths(tmp_path)[which]
    _no_run(monkeypatch)
    assert main(["run", str(PAPER), "--out", str(out), "--backend", "numpy"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "--out" in err
    assert len(err.splitlines()) == 1


def test_an_unwritable_file_system_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    import tempfile

    def read_only(*a, **k):
        raise OSError(30, "Read-only file system")
    _no_run(monkeypatch)
    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    assert main(["run", str(PAPER), "--out", str(tmp_path / "o"), "--backend", "numpy"]) == 2
    assert "Read-only file system" in capsys.readouterr().err


@pytest.mark.parametrize("which", ["broken link", "300-character name"])
def test_animate_checks_its_out_before_loading(tmp_path, capsys, which):
    out = _paths(tmp_path)[which]
    out = out.with_name(out.name + ".gif") if which != "broken link" else out
    if which == "broken link":
        (tmp_path / "b.gif").symlink_to(tmp_path / "nowhere.gif")
        out = tmp_path / "b.gif"
    assert main(["animate", str(tmp_path / "no_run"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "no such run folder" not in err  # refused before the load


def test_check_output_dir_escapes_control_characters():
    with pytest.raises(OutputError) as exc:
        from ti_encircle.results.outpaths import check_output_dir

        check_output_dir("/proc/\x1b[2J\nforged", "--out")
    assert "\x1b" not in str(exc.value) and "\n" not in str(exc.value)


def test_lock_waits_for_nothing(tmp_path, held):
    from ti_encircle.results.locks import FolderBusyError, folder_lock  # noqa: F401

    out = tmp_path / "o"
    held(out)
    t = time.monotonic()
    with pytest.raises(FolderBusyError):
        with folder_lock(out, "x"):
            pass
    assert time.monotonic() - t < 1.0
