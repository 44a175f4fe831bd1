"""``validate`` reports exactly what ``run`` does (issue 27): for every scheme and every kind of
``communication`` section, both accept or both refuse with the same words, and the scheme
``validate`` names is the one ``run`` records; ``auto`` never resolves to a scheme a section refuses;
no printed advice names a refused scheme. Every shipped scenario and experiment validates."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from ti_encircle.cli.main import main
from ti_encircle.config import load_config
from ti_encircle.features.base import SCHEMES
from ti_encircle.features.registry import config_refusals
from ti_encircle.problem.scheme_choice import choose_scheme
from ti_encircle.topology import build_topology

ROOT = Path(__file__).resolve().parent.parent

#: One of each kind of ``communication`` section (None: absent).
SECTIONS = {
    "absent": None,
    "perfect": "{}",
    "noise": "{noise: {std: 0.01, seed: 3}}",
    "delay": "{delay: 0.002}",
    "loss": "{loss: {model: bernoulli, p: 0.2, seed: 4}}",
    "dropout": "{dropout: [{follower: 3, t: 0.001}]}",
    "switching": "{switching: {kind: proximity, radius: 3.0, every: 2}}",
}
SCHEME_LINE = re.compile(r"^  scheme: (.*) \((auto|requested)", re.M)


def _sets(scheme: str, section: str | None) -> list[str]:
    out = [f"integration.scheme={scheme}", "integration.t_final=0.003", "integration.dt=0.001",
           "integration.record_interval=1", "integration.backend=numpy"]
    return out + ([f"communication={section}"] if section is not None else [])


def _validate(capsys, cfg: Path, sets) -> tuple[int, str, str]:
    rc = main(["validate", str(cfg), *[a for s in sets for a in ("--set", s)]])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.mark.parametrize("section", list(SECTIONS))
@pytest.mark.parametrize("scheme", ["auto", *SCHEMES])
def test_validate_and_run_agree(scheme, section, configs_dir, tmp_path, capsys):
    cfg = configs_dir / "paper.yaml"
    sets = _sets(scheme, SECTIONS[section])
    v_rc, v_out, v_err = _validate(capsys, cfg, sets)
    out = tmp_path / "run"
    r_rc = main(["run", str(cfg), *[a for s in sets for a in ("--set", s)], "--out", str(out),
                 "--no-figures", "--quiet"])
    r = capsys.readouterr()
    assert v_rc == r_rc, (v_out, v_err, r.out, r.err)
    assert "Traceback" not in v_err + r.err
    if section not in ("absent", "perfect") and scheme in ("auto", "sampled"):  # all sampled,
        assert v_rc == 0, v_err  # switching by proximity included (docs/sampled.md)
        assert json.loads((out / "summary.json").read_text())["scheme"] == "sampled"
    if v_rc == 0:
        summary = json.loads((out / "summary.json").read_text())
        label = SCHEME_LINE.search(v_out).group(1)
        assert summary["scheme_choice"]["label"] == label  # validate names what ran
        assert summary["scheme"] in SCHEMES and summary["scheme"] in label or \
            summary["scheme_choice"]["meaning"] in label
        # advice names only schemes this configuration accepts
        c = load_config(cfg, sets)
        for s in SCHEMES:
            if config_refusals(c, s):
                assert f"integration.scheme: {s}" not in v_out
    else:
        assert v_rc == 2 and v_err.strip() and r.err.strip()
        assert v_err.split("error:", 1)[1] == r.err.split("error:", 1)[1]  # the same words
        assert scheme != "auto" or not [s for s in SCHEMES
                                        if not config_refusals(load_config(cfg, sets), s)]


@pytest.mark.parametrize("section", [k for k, v in SECTIONS.items() if v not in (None, "{}")])
def test_auto_never_resolves_to_a_refused_scheme(section, configs_dir):
    for count, dt in ((4, 1e-3), (4, 1e-5), (40, 1e-3)):
        sets = [f"communication={SECTIONS[section]}", f"integration.dt={dt}"]
        if count != 4:
            sets += [f"followers.count={count}", "followers.p0=null",
                     "followers.init={distribution: uniform_disk, radius: 10, seed: 1}",
                     "topology.pinned=[1, 11, 21, 31]"]
        cfg = load_config(configs_dir / "paper.yaml", sets)
        choice = choose_scheme(cfg, build_topology(cfg))
        assert not config_refusals(cfg, choice.scheme)
        for w in choice.warnings:  # no advice that this configuration would refuse
            for s in SCHEMES:
                if config_refusals(cfg, s):
                    assert f"integration.scheme: {s}" not in w


def _shipped():
    files = sorted((ROOT / "configs").glob("*.yaml")) + sorted((ROOT / "experiments").rglob("*.yaml"))
    return [f for f in files if "shared" not in f.name]  # shared.yaml: an experiment's base


@pytest.mark.parametrize("path", _shipped(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_file_validates_and_its_scheme_is_the_runs(path, capsys):
    rc, out, err = _validate(capsys, path, [])
    assert rc == 0, err
    if "an experiment file" in out:
        return  # its cases were validated and estimated, each with the scheme its run resolves
    cfg = load_config(path)
    choice = choose_scheme(cfg, build_topology(cfg))
    assert SCHEME_LINE.search(out).group(1) == choice.label
    assert not config_refusals(cfg, choice.scheme)
