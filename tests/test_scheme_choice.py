"""integration.scheme: auto and explicit Euler's chattering band (docs/model.md, "Choosing the
scheme")."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.problem.scheme_choice import BAND_MARGIN, chattering_band, choose_scheme
from ti_encircle.topology import build_topology

ROOT = Path(__file__).resolve().parent.parent
BANDS = ROOT / "experiments" / "band_calibration" / "bands.json"


def _choice(configs_dir, *overrides):
    cfg = load_config(configs_dir / "paper.yaml", list(overrides))
    return choose_scheme(cfg, build_topology(cfg))


def test_band_estimate_matches_measured_bands():
    """The estimate against the recorded explicit runs of experiments/band_calibration: where the
    measured band is below 0.1, measured / estimated lies within [0.25, 2.5]."""
    rows = json.loads(BANDS.read_text())
    ratios = []
    for r in rows:
        g = r["gains"] if r["gains"] == "paper" else float(r["gains"])
        cfg = load_config(ROOT / "configs" / "paper.yaml", {
            "followers.count": r["m"], "followers.p0": None,
            "followers.init": {"distribution": "uniform_box", "seed": 0},
            "topology.kind": r["kind"], "topology.pinned": [1],
            "observers.target.beta": g, "observers.leader.kappa": g,
            "integration.dt": r["dt"], "integration.t_final": 1.0, "integration.record_interval": 1})
        est = chattering_band(cfg, build_topology(cfg))
        assert build_topology(cfg).lambda_min_h == pytest.approx(r["lam_min"], rel=1e-6)
        for which in ("target", "leader"):
            if r[f"band_{which}"] < 0.1:
                ratios.append(r[f"band_{which}"] / est[f"{which}_observer"])
    ratios = np.array(ratios)
    assert len(ratios) >= 60
    assert 0.25 <= ratios.min() and ratios.max() <= 2.5
    assert 0.7 <= np.median(ratios) <= 1.3


def test_band_is_linear_in_dt_and_the_gain(configs_dir):
    a = chattering_band(*_cfg_topo(configs_dir, "integration.dt=1e-3"))
    b = chattering_band(*_cfg_topo(configs_dir, "integration.dt=1e-4"))
    c = chattering_band(*_cfg_topo(configs_dir, "integration.dt=1e-4", "observers.target.beta=8"))
    assert a["target_observer"] == pytest.approx(10 * b["target_observer"])
    assert c["target_observer"] > b["target_observer"] and a["target_observer"] > 2 * a["leader_observer"] * 0.99


def _cfg_topo(configs_dir, *overrides):
    cfg = load_config(configs_dir / "paper.yaml", list(overrides))
    return cfg, build_topology(cfg)


def test_auto_picks_explicit_only_well_below_the_tolerance(configs_dir):
    ch = _choice(configs_dir)  # the paper scenario: dt = 1e-3
    assert ch.requested == "auto" and ch.scheme == "implicit" and not ch.warnings
    assert 0.02 < ch.band["target_observer"] < 0.05  # measured: 3.3e-2
    assert "not below settle_tol / 10" in ch.reason
    ch = _choice(configs_dir, "integration.dt=1e-5")
    assert ch.scheme == "explicit" and "below settle_tol / 10" in ch.reason
    assert max(ch.band.values()) < 1e-2 / BAND_MARGIN
    ch = _choice(configs_dir, "integration.scheme=implicit")
    assert ch.scheme == "implicit" and not ch.warnings


def test_explicit_near_its_band_warns(configs_dir):
    ch = _choice(configs_dir, "integration.scheme=explicit", "integration.dt=1e-4")
    assert ch.scheme == "explicit" and len(ch.warnings) == 1
    w = ch.warnings[0]
    assert "within 10x of metrics.settle_tol" in w and "integration.dt <=" in w
    ch = _choice(configs_dir, "integration.scheme=explicit", "integration.dt=1e-3")
    assert "above metrics.settle_tol" in ch.warnings[0]
    assert not _choice(configs_dir, "integration.scheme=explicit", "integration.dt=1e-5").warnings


def test_summary_says_which_scheme_and_why(configs_dir, capsys):
    from ti_encircle.cli.main import format_summary

    res = simulate(configs_dir / "paper.yaml", overrides=[
        "integration.scheme=explicit", "integration.dt=1e-4",
        "integration.t_final=1", "integration.record_interval=100"])
    s = res.summary
    assert s["scheme"] == "explicit" and s["scheme_choice"]["requested"] == "explicit"
    assert len(s["warnings"]) == 1
    text = format_summary(s)
    assert "scheme: explicit Euler, dt = 0.0001 s (requested" in text
    assert "explicit scheme (explicit Euler) on taichi" in text
    assert "WARNING: explicit Euler's estimated" in text
    assert s["scheme_choice"]["meaning"] == "explicit Euler"
    json.dumps(s, allow_nan=False)
