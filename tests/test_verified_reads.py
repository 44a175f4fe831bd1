"""What is read back is verified (issue 32): resumed sweeps check every kept row and file, loaders
check every array and field against the saved config, and nothing read is trusted or followed
outside its folder."""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

import ti_encircle.simulation as simulation_module
from helpers import PAPER, TINY, finished_sweep
from ti_encircle import load
from ti_encircle.cli.main import main
from ti_encircle.errors import ConfigError, TiEncircleError
from ti_encircle.errors import ResultsFormatError

QUICK = {**TINY, "integration.backend": "numpy", "integration.t_final": 0.3}


# ----------------------------------------------------------------------------- 3. resumes
@pytest.fixture(scope="module")
def kept_sweep(tmp_path_factory):
    """A finished two-case sweep with keep: timeseries."""
    return finished_sweep(tmp_path_factory.mktemp("kept"), QUICK, [4, 5], keep=True)


@pytest.fixture
def resume(kept_sweep, tmp_path, monkeypatch, capsys):
    exp, src = kept_sweep
    out = tmp_path / "out"
    shutil.copytree(src, out)
    calls: list[int] = []
    real = simulation_module.simulate

    def counting(cfg, *a, **k):
        calls.append(cfg.followers.count)
        return real(cfg, *a, **k)
    monkeypatch.setattr(simulation_module, "simulate", counting)

    def go(edit):
        edit(out)
        capsys.readouterr()
        rc = main(["sweep", str(exp), "--out", str(out), "--quiet", "--no-figures"])
        err = capsys.readouterr().err
        assert rc == 0 and "Traceback" not in err, err
        rows = json.loads((out / "results.json").read_text())["rows"]
        assert [r["status"] for r in rows] == ["ok", "ok"]
        return calls, err, out
    return go


def _results(fn):
    def edit(out: Path):
        p = out / "results.json"
        d = json.loads(p.read_text())
        fn(d)
        p.write_text(json.dumps(d))
    return edit


def test_a_row_whose_digest_is_deleted_is_rerun(resume):
    def edit(d):
        del d["row_digests"][d["rows"][0]["case_key"]]
        d["rows"][0]["final.distance_error_max"] = 1e-9
    calls, err, _ = resume(_results(edit))
    assert calls == [4] and "rows[0] (case 0 (followers.count=4)): it has no digest" in err


def test_a_truncated_kept_time_series_is_named_and_rerun(resume, kept_sweep):
    def edit(out):
        f = next((out / "timeseries").glob("*.npz"))
        f.write_bytes(f.read_bytes()[:100])
    calls, err, out = resume(edit)
    assert len(calls) == 1 and "does not match its digest (truncated or replaced)" in err


def test_a_deleted_kept_time_series_is_rerun(resume):
    calls, err, _ = resume(lambda out: [f.unlink() for f in (out / "timeseries").glob("*.npz")])
    assert sorted(calls) == [4, 5] and err.count("is missing") == 2


@pytest.mark.parametrize("value", ["NaN", "Infinity", "-Infinity"])
def test_a_non_finite_number_in_results_json_is_rerun_not_a_crash(resume, value):
    def edit(out):
        p = out / "results.json"
        p.write_text(p.read_text().replace('"lambda_min_H": ', f'"lambda_min_H": {value}, "x_": ', 1))
    calls, err, _ = resume(edit)
    assert calls == [4] and "runs again" in err


def test_a_timeseries_path_outside_the_folder_is_not_followed(resume, tmp_path):
    secret = tmp_path / "secret.npz"
    np.savez(secret, t=np.zeros(3))

    def edit(d):
        d["rows"][1]["timeseries"] = str(secret)
        from ti_encircle.studies.trust import row_digest
        d["row_digests"][d["rows"][1]["case_key"]] = row_digest(d["rows"][1])  # consistent edit
    calls, err, out = resume(_results(edit))
    assert calls == [5] and "its time series is" in err
    assert json.loads((out / "results.json").read_text())["rows"][1]["timeseries"].startswith("timeseries/")


def test_load_case_timeseries_follows_no_edited_path(kept_sweep, tmp_path):
    from ti_encircle.studies import load_case_timeseries
    from ti_encircle.studies.trust import row_digest

    _, src = kept_sweep
    out = tmp_path / "out"
    shutil.copytree(src, out)
    assert "agents" in load_case_timeseries(out, 0)
    d = json.loads((out / "results.json").read_text())
    d["rows"][0]["timeseries"] = "../../etc/passwd"
    d["row_digests"][d["rows"][0]["case_key"]] = row_digest(d["rows"][0])
    (out / "results.json").write_text(json.dumps(d))
    with pytest.raises(ResultsFormatError, match="its time series is '../../etc/passwd'"):
        load_case_timeseries(out, 0)


# ----------------------------------------------------------------------------- 4. loaders
@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from ti_encircle.config import load_config

    d = tmp_path_factory.mktemp("run") / "run"
    simulation_module.simulate(load_config(PAPER, QUICK), progress=False).save(d, figures=False)
    return d


def _npz(fn):
    def edit(d: Path):
        p = d / "timeseries.npz"
        with np.load(p) as z:
            arrays = {k: z[k] for k in z.files}
        fn(arrays)
        np.savez_compressed(p, **arrays)
    return edit


def _summary(fn):
    def edit(d: Path):
        p = d / "summary.json"
        s = json.loads(p.read_text())
        fn(s)
        p.write_text(json.dumps(s))
    return edit


def _append_entry(name: str, data: bytes):
    def edit(d: Path):
        with zipfile.ZipFile(d / "timeseries.npz", "a", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr(name, data)
    return edit


def _npy(a) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, a)
    return buf.getvalue()


def _replace_agents_with_more_data(d: Path):
    p = d / "timeseries.npz"
    with np.load(p) as z:
        arrays = {k: z[k] for k in z.files if k != "agents"}
        shape = z["agents"].shape
    np.savez_compressed(p, **arrays)
    _append_entry("agents.npy", _npy(np.zeros(shape)) + b"\0" * 5_000_000)(d)


MUTATIONS = {
    "truncated npz": (lambda d: (d / "timeseries.npz").write_bytes((d / "timeseries.npz").read_bytes()[:300]),
                      "timeseries.npz: not readable"),
    "empty npz": (lambda d: (d / "timeseries.npz").write_bytes(b""), "timeseries.npz: not readable"),
    "wrong shape": (_npz(lambda a: a.update(agents=a["agents"][:, :2])), "entry 'agents': shape"),
    "wrong dtype": (_npz(lambda a: a.update(u=a["u"].astype(np.int16))), "entry 'u': dtype int16"),
    "wrong size": (_npz(lambda a: a.update(t=a["t"][:2])), "entry 't': shape (2,)"),
    "missing array": (_npz(lambda a: a.pop("s")), "arrays ['s'] missing"),
    "missing stats": (_npz(lambda a: a.pop("stats.last_exceed_target")), "stats.last_exceed_target"),
    "object array": (_append_entry("stats.evil.npy", _npy(np.array([1, None], dtype=object))),
                     "entry 'stats.evil'"),
    "decompression bomb": (_replace_agents_with_more_data, "more than its shape holds"),
    "summary T1_max a string": (_summary(lambda s: s.update(T1_max="fast")), "field T1_max"),
    "summary T1_max missing": (_summary(lambda s: s.pop("T1_max")), "field T1_max missing"),
    "summary n_steps": (_summary(lambda s: s.update(n_steps=3)), "field n_steps"),
    "summary wall_time": (_summary(lambda s: s.update(wall_time="1 s")), "field wall_time"),
    "summary config followers": (_summary(lambda s: s["config"]["followers"].update(count=3)),
                                 "summary.json: field n_followers"),
    "summary config invalid": (_summary(lambda s: s["config"]["integration"].update(dt=-1)),
                               "summary.json, field config"),
    "summary not JSON": (lambda d: (d / "summary.json").write_text("{"), "summary.json: not readable"),
    "summary deep": (lambda d: (d / "summary.json").write_text("[" * 100_000), "summary.json: not readable"),
    "summary format": (_summary(lambda s: s.update(format_version="one")), "format_version"),
}


@pytest.mark.parametrize("name", list(MUTATIONS))
def test_load_names_the_file_and_the_field(run_dir, tmp_path, name):
    edit, match = MUTATIONS[name]
    d = tmp_path / "run"
    shutil.copytree(run_dir, d)
    edit(d)
    with pytest.raises(TiEncircleError) as exc:
        load(d)
    assert match in str(exc.value)


@pytest.mark.parametrize("name", ["truncated npz", "wrong shape", "summary T1_max missing"])
def test_animate_on_a_damaged_run_is_one_message(run_dir, tmp_path, capsys, name):
    d = tmp_path / "run"
    shutil.copytree(run_dir, d)
    MUTATIONS[name][0](d)
    assert main(["animate", str(d), "--out", str(tmp_path / "a.gif")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and MUTATIONS[name][1] in err
    assert not (tmp_path / "a.gif").exists()


def test_the_loader_refuses_arrays_past_the_memory_limit(run_dir):
    from ti_encircle.results.npz_check import read_bounded_npz, read_checked_npz
    from ti_encircle.results.fields import OPTIONAL_ARRAYS, SINGLE_ARRAYS

    npz = run_dir / "timeseries.npz"
    with pytest.raises(ResultsFormatError, match="over the memory limit"):
        read_checked_npz(npz, 4, None, (7, 8), SINGLE_ARRAYS, OPTIONAL_ARRAYS, memory_limit=1000)
    with pytest.raises(ResultsFormatError, match="over the memory limit"):
        read_bounded_npz(npz, memory_limit=1000)
    assert "agents" in read_bounded_npz(npz, memory_limit=10**8)


def test_a_saved_null_bound_loads(run_dir, tmp_path):
    import math

    d = tmp_path / "run"
    shutil.copytree(run_dir, d)
    _summary(lambda s: s.update(T1_max=None))(d)
    assert math.isnan(load(d).t1_max)


# ----------------------------------------------------------------------------- 6. messages
def _write(tmp_path, doc) -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


@pytest.mark.parametrize("key", ["bad\nkey: forged line", "x\x1b[31mred\x1b[0m", "rtl\u202eevil", "a\rb"])
def test_a_key_with_control_characters_is_one_escaped_line(tmp_path, capsys, key):
    doc = yaml.safe_load(PAPER.read_text())
    doc["followers"][key] = 1
    assert main(["validate", str(_write(tmp_path, doc))]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 2  # the header and one problem
    assert not any(c in err for c in "\x1b\r\u202e")


def test_control_characters_in_any_error_are_escaped(tmp_path, capsys):
    assert main(["run", str(tmp_path / "no\x1b[2Jsuch.yaml")]) == 2
    assert "\x1b" not in capsys.readouterr().err


@pytest.mark.parametrize("section", ["ensemble", "limits", "vehicle", "safety", "communication"])
def test_a_null_section_beside_another_error_gives_the_other_error(tmp_path, capsys, section):
    doc = yaml.safe_load(PAPER.read_text())
    doc[section] = None
    doc["controller"] = {**doc.get("controller", {}), "sigma": "fast"}
    assert main(["validate", str(_write(tmp_path, doc))]) == 2
    err = capsys.readouterr().err
    assert "controller.sigma" in err and "validation error" not in err and "Traceback" not in err


# ----------------------------------------------------------------------------- 7. assignment
@pytest.mark.parametrize("section, field, value", [("integration", "dt", float("nan")),
                                                   ("followers", "count", 10**7),
                                                   ("topology", "kind", "complete"),
                                                   (None, "integration", None)])
def test_a_loaded_config_refuses_assignment(section, field, value):
    from ti_encircle.config import load_config

    cfg = load_config(PAPER)
    target = cfg if section is None else getattr(cfg, section)
    before = getattr(target, field)
    with pytest.raises(ConfigError, match=r"cannot be changed in place.*cfg\.replace"):
        setattr(target, field, value)
    assert getattr(target, field) == before


def test_replace_validates_the_changed_copy_as_a_whole():
    from ti_encircle.config import load_config

    cfg = load_config(PAPER)
    assert cfg.replace({"integration.dt": 2e-4}).integration.dt == 2e-4
    assert cfg.integration.dt != 2e-4
    with pytest.raises(ConfigError, match="integration.dt"):
        cfg.replace({"integration.dt": float("nan")})
    with pytest.raises(ConfigError, match="needs about"):  # the memory estimate, too
        cfg.replace({"followers.count": 10**7, "followers.p0": None, "topology.kind": "complete",
                     "followers.init": {"distribution": "uniform_box"}})


# ----------------------------------------------------------------------------- 5. bounded counts
@pytest.mark.parametrize("argv, match", [(["bench", "--repeat", "1000000000"], "--repeat: 1000000000 is out of range"),
                                         (["bench", "--sizes", ",".join(["4"] * 1000)], "--sizes"),
                                         (["bench", "--members", "1000000000000"], "--members")])
def test_repeat_like_counts_are_bounded(tmp_path, capsys, monkeypatch, argv, match):
    assert main([*argv, "--out", str(tmp_path / "b")]) == 2
    assert match in capsys.readouterr().err
    assert not (tmp_path / "b").exists()


def test_a_long_yaml_list_is_refused_at_once_with_the_advice(tmp_path, capsys):
    import time

    from ti_encircle.config.safe_yaml import MAX_YAML_BYTES

    p = tmp_path / "big.yaml"
    text = PAPER.read_text() + "\nextra: [" + ", ".join(["1.5"] * (MAX_YAML_BYTES // 5 + 10)) + "]\n"
    p.write_text(text)
    t = time.monotonic()
    assert main(["validate", str(p)]) == 2
    assert time.monotonic() - t < 3
    assert "followers.init" in capsys.readouterr().err


def test_many_yaml_values_are_refused_with_the_advice(monkeypatch):
    from ti_encircle.config import safe_yaml

    assert safe_yaml.MAX_YAML_NODES <= 50_000
    monkeypatch.setattr(safe_yaml, "MAX_YAML_NODES", 2000)  # the same refusal, sooner
    text = "p0:\n" + "".join(f"- [{i}, {i}]\n" for i in range(1000))
    with pytest.raises(ConfigError, match="more than 2,000 values; for a large swarm use followers.init"):
        safe_yaml.load_yaml_text(text, "x")


def test_a_json_scenario_with_long_lists_takes_the_fast_path(tmp_path):
    import time

    from ti_encircle.config import load_config

    doc = yaml.safe_load(PAPER.read_text())
    m = 20_000
    doc["followers"] = {**doc["followers"], "count": m,
                        "p0": np.random.default_rng(0).uniform(-50, 50, (m, 2)).round(3).tolist()}
    doc["topology"] = {"kind": "ring", "pinned": [1]}
    for k in ("alpha", "beta"):
        doc.setdefault("observers", {}).setdefault("target", {})
    p = tmp_path / "big.yaml"
    p.write_text(json.dumps(doc))
    t = time.monotonic()
    try:
        cfg = load_config(p)
        assert cfg.followers.count == m
    except ConfigError as exc:  # checks of the scenario itself may refuse it; the parse was fast
        assert "values; for a large swarm" not in str(exc)
    assert time.monotonic() - t < 15


def test_json_fast_path_keeps_the_checks():
    from ti_encircle.config.safe_yaml import load_yaml_text

    with pytest.raises(ConfigError, match="duplicate key 'a'"):
        load_yaml_text('{"a": 1, "a": 2}', "x")
    with pytest.raises(ConfigError, match="nested more than"):
        load_yaml_text("[" * 100 + "]" * 100, "x")


# ----------------------------------------------------------------------------- 8. memory
def test_a_switching_schedule_with_a_complete_graph_is_refused_at_once():
    import resource
    import time

    from ti_encircle.config import load_config

    t = time.monotonic()
    with pytest.raises(ConfigError, match=r"communication\.switching\.graphs\[1\]\.kind: this run needs about"):
        load_config(PAPER, {"followers.count": 20_000, "followers.p0": None,
                            "followers.init": {"distribution": "uniform_box", "seed": 0},
                            "integration.scheme": "explicit", "topology.kind": "ring",
                            "communication": {"switching": {"kind": "schedule", "dwell": 1.0,
                                                            "graphs": [{"kind": "ring"}, {"kind": "complete"}]}}})
    assert time.monotonic() - t < 3
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss < 3 * 2**20  # KiB: far from 3.6 GB


def test_animation_frames_are_in_the_estimate(run_dir, tmp_path, capsys):
    from ti_encircle.plots.animation import frames_bytes

    assert frames_bytes(200, 600) > 10 * 2**30  # the default 200 frames at dpi 600: about 12 GiB
    need = frames_bytes(11, 600)
    assert main(["animate", str(run_dir), "--out", str(tmp_path / "a.gif"), "--dpi", "600",
                 "--max-memory", str(int(need // 2))]) == 2
    err = capsys.readouterr().err
    assert "--dpi 600:" in err and "a lower --dpi" in err
    assert not (tmp_path / "a.gif").exists()
