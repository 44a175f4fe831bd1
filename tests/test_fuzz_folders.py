"""Property-based fuzzing of what is read back (issue 32), in the slow tier.

Run folders: Hypothesis mutates a saved run's ``timeseries.npz`` (bytes cut or flipped, an entry
dropped, replaced by an array of another shape or dtype, or added) and ``summary.json`` (a value
replaced by any JSON, NaN included, a key removed, the text cut). :func:`ti_encircle.load` must
give a result or a :class:`~ti_encircle.errors.TiEncircleError`, never another exception, and a
result it gives holds arrays of the shapes the saved configuration implies.

Sweep folders: Hypothesis mutates a finished sweep's ``results.json`` (rows, digests, the text) and
resumes it. The resume must exit 0 without a traceback, end with one ``ok`` row per case, and keep
no row that differs from what the run wrote: whatever was changed was rerun, never trusted.
"""

from __future__ import annotations

import copy
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import ti_encircle.simulation as simulation_module  # noqa: E402
from helpers import PAPER, TINY, finished_sweep  # noqa: E402
from ti_encircle.errors import TiEncircleError  # noqa: E402

pytestmark = pytest.mark.slow

QUICK = {**TINY, "integration.backend": "numpy", "integration.t_final": 0.3}
SETTINGS = settings(max_examples=120, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.function_scoped_fixture])

_JSON = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-(2**65), 2**65),
              st.floats(allow_nan=True, allow_infinity=True),
              st.sampled_from(["", "x", "ok", "failed", "timeseries/x.npz", "../../etc/passwd",
                               "/etc/passwd", "a\nb", "\x1b[2J", "NaN", "1e309"])),
    lambda kids: st.one_of(st.lists(kids, max_size=4),
                           st.dictionaries(st.sampled_from(["a", "rows", "case_key", "status", "t"]),
                                           kids, max_size=3)),
    max_leaves=6)


def _paths(obj, prefix=()):
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out += _paths(v, prefix + (i,))
    return out


def _set(obj, path, value, delete=False):
    for p in path[:-1]:
        obj = obj[p]
    if delete and isinstance(obj, dict):
        del obj[path[-1]]
    elif delete and isinstance(obj, list):
        obj.pop(path[-1])
    else:
        obj[path[-1]] = value


@st.composite
def json_mutation(draw, base):
    """``base`` (a JSON document) with 1 to 3 values replaced or deleted; or None: cut the text."""
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        _set(doc, path, draw(_JSON), delete=draw(st.booleans()))
    return doc


# ----------------------------------------------------------------------------- run folders
@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from ti_encircle.config import load_config

    d = tmp_path_factory.mktemp("run") / "run"
    cfg = load_config(PAPER, {**QUICK, "output.observer_components": True})
    simulation_module.simulate(cfg, progress=False).save(d, figures=False)
    return d


def _arrays(run_dir: Path) -> dict[str, np.ndarray]:
    with np.load(run_dir / "timeseries.npz") as z:
        return {k: z[k] for k in z.files}


_DTYPES = st.sampled_from([np.float64, np.float32, np.int64, np.int8, np.bool_, np.complex128, "U3"])


@st.composite
def npz_mutation(draw, names):
    kind = draw(st.sampled_from(["cut", "flip", "drop", "replace", "add"]))
    if kind in ("cut", "flip"):
        return kind, draw(st.floats(0, 1)), draw(st.integers(0, 255))
    name = draw(st.sampled_from(names)) if kind != "add" else draw(
        st.sampled_from(["stats.extra", "evil", "t2", "stats."]))
    shape = tuple(draw(st.lists(st.integers(0, 7), max_size=4)))
    return kind, name, (shape, draw(_DTYPES))


def _apply_npz(d: Path, mutation, arrays):
    p = d / "timeseries.npz"
    kind = mutation[0]
    if kind == "cut":
        data = p.read_bytes()
        p.write_bytes(data[: int(mutation[1] * len(data))])
        return
    if kind == "flip":
        data = bytearray(p.read_bytes())
        i = int(mutation[1] * (len(data) - 1))
        data[i] ^= mutation[2] or 1
        p.write_bytes(bytes(data))
        return
    arrays = dict(arrays)
    name, (shape, dtype) = mutation[1], mutation[2]
    if kind == "drop":
        arrays.pop(name, None)
    else:
        arrays[name] = np.zeros(shape, dtype=dtype)
    np.savez_compressed(p, **arrays)


def _check_loaded(res, cfg_m: int):
    n = cfg_m + 1
    r = len(res.t)
    assert res.agents.shape == (r, n, 6) and res.u.shape == (r, n, 2)
    assert res.target.shape == (r, 6) and res.final_state.shape == (n, 20)
    from ti_encircle.plots.animation import RunView

    RunView.of(res)  # what animate reads first


@SETTINGS
@given(data=st.data())
def test_mutated_run_folders_load_or_say_why(run_dir, data):
    from ti_encircle import load

    arrays = _arrays(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "run"
        shutil.copytree(run_dir, d)
        if data.draw(st.booleans(), label="mutate npz"):
            _apply_npz(d, data.draw(npz_mutation(sorted(arrays)), label="npz"), arrays)
        if data.draw(st.booleans(), label="mutate summary"):
            if data.draw(st.integers(0, 9), label="cut summary") == 0:
                text = (d / "summary.json").read_text()
                (d / "summary.json").write_text(text[: data.draw(st.integers(0, len(text)))])
            else:
                doc = data.draw(json_mutation(summary), label="summary")
                (d / "summary.json").write_text(json.dumps(doc))
        try:
            res = load(d)
        except TiEncircleError as exc:
            assert "\x1b" not in str(exc)
            return
        _check_loaded(res, res.config.followers.count)


# ----------------------------------------------------------------------------- sweep folders
@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    return finished_sweep(tmp_path_factory.mktemp("sweep"), QUICK, [4, 5], keep=True)


@st.composite
def results_mutation(draw, base):
    kind = draw(st.sampled_from(["json", "json", "json", "cut", "nan", "rows", "file"]))
    if kind == "json":
        return kind, draw(json_mutation(base))
    if kind == "cut":
        return kind, draw(st.floats(0, 1))
    if kind == "nan":
        return kind, draw(st.sampled_from(["NaN", "Infinity", "-Infinity", "1e999"]))
    if kind == "rows":
        return kind, draw(st.sampled_from(["duplicate", "reverse", "drop_digests", "swap_keys"]))
    return kind, draw(st.sampled_from(["truncate", "delete", "swap", "garbage"]))


def _apply_results(out: Path, mutation):
    p = out / "results.json"
    kind, arg = mutation
    if kind == "json":
        p.write_text(json.dumps(arg))
    elif kind == "cut":
        text = p.read_text()
        p.write_text(text[: int(arg * len(text))])
    elif kind == "nan":
        text = p.read_text()
        p.write_text(text.replace('"T1_max": ', f'"T1_max": {arg}, "_x": ', 1))
    elif kind == "rows":
        d = json.loads(p.read_text())
        rows = d["rows"]
        if arg == "duplicate":
            rows.append(dict(rows[0]))
        elif arg == "reverse":
            rows.reverse()
        elif arg == "drop_digests":
            d.pop("row_digests")
        else:
            rows[0]["case_key"], rows[1]["case_key"] = rows[1]["case_key"], rows[0]["case_key"]
        p.write_text(json.dumps(d))
    else:
        files = sorted((out / "timeseries").glob("*.npz"))
        if arg == "truncate":
            files[0].write_bytes(files[0].read_bytes()[:50])
        elif arg == "delete":
            files[0].unlink()
        elif arg == "swap":
            a, b = files[0].read_bytes(), files[1].read_bytes()
            files[0].write_bytes(b)
            files[1].write_bytes(a)
        else:
            files[1].write_bytes(b"PK\x03\x04" + b"\0" * 100)


@SETTINGS
@given(data=st.data())
def test_mutated_sweep_folders_resume_and_trust_nothing_changed(sweep_dir, data, monkeypatch, capsys):
    from ti_encircle.cli.main import main

    exp, src = sweep_dir
    original = json.loads((src / "results.json").read_text())
    by_key = {r["case_key"]: r for r in original["rows"]}
    mutation = data.draw(results_mutation(original), label="mutation")
    ran: list[int] = []
    real = simulation_module.simulate

    def counting(cfg, *a, **k):
        ran.append(cfg.followers.count)
        return real(cfg, *a, **k)
    monkeypatch.setattr(simulation_module, "simulate", counting)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        shutil.copytree(src, out)
        _apply_results(out, mutation)
        capsys.readouterr()
        rc = main(["sweep", str(exp), "--out", str(out), "--quiet", "--no-figures"])
        err = capsys.readouterr().err
        assert rc == 0 and "Traceback" not in err, err
        rows = json.loads((out / "results.json").read_text())["rows"]
        assert [r["followers.count"] for r in rows] == [4, 5]
        assert all(r["status"] == "ok" for r in rows)
        from ti_encircle.studies.trust import file_digest

        for r in rows:
            if r["followers.count"] not in ran:  # kept: exactly what the run wrote, file intact
                assert r == by_key[r["case_key"]], (mutation, r)
            path = out / r["timeseries"]
            assert file_digest(path) == r["timeseries_sha256"]
