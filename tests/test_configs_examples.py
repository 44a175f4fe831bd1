"""The feature examples of configs/ (issue 29): one file per capability, each ending encircled.

Default tier: every file in configs/ passes ``ti-encircle validate`` with no warning, and each
feature example uses the feature it is named for and says, in its comments, what it shows, the
expected outcome and the run time. Slow tier (``-m slow``, about a minute per file on 2 cores):
each feature example runs to its horizon and ends encircled -- both observers and the formation
settled (each held for ``metrics.min_dwell`` before t_final) and the final distance error within
``metrics.formation_distance_tol``; for the ensemble, in every member -- plus a check of what
the feature itself claims (no collision, the target on its circle, the turned ring, the
delivered fraction).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.cli.main import main
from ti_encircle.config import load_config

from helpers import FEATURE_CONFIGS

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
ALL = sorted(CONFIGS.glob("*.yaml"))
FEATURES = [CONFIGS / name for name in FEATURE_CONFIGS]


@pytest.mark.parametrize("path", ALL, ids=lambda p: p.name)
def test_every_config_validates_without_a_warning(path, capsys):
    assert main(["validate", str(path)]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "WARNING" not in out, out


def test_every_feature_has_its_config():
    assert all(p.is_file() for p in FEATURES), [p.name for p in FEATURES if not p.is_file()]


@pytest.mark.parametrize("path", FEATURES, ids=lambda p: p.name)
def test_feature_config_says_what_it_shows_expects_and_costs(path):
    text = path.read_text()
    for heading in ("What it shows", "Expected outcome", "Run time",
                    f"ti-encircle run configs/{path.name}"):
        assert heading in text, (path.name, heading)


def test_each_feature_config_uses_its_feature():
    cfg = {p.name: load_config(p) for p in FEATURES}
    a = cfg["avoidance.yaml"]
    assert a.vehicle is not None and a.safety is not None
    assert cfg["maneuver.yaml"].target.input is not None
    assert cfg["rotation.yaml"].controller.omega != 0.0
    c = cfg["communication.yaml"]
    assert c.communication is not None and not c.communication.is_perfect()
    assert c.integration.scheme == "explicit"  # the section runs with the explicit scheme only
    assert cfg["ensemble.yaml"].ensemble is not None and cfg["ensemble.yaml"].ensemble.size > 1
    assert cfg["swarm_10k.yaml"].followers.count >= 10_000


def assert_encircled(res, where: str) -> None:
    s = res.summary
    st = s["settling_time"]
    for key in ("target_observer", "leader_observer", "formation"):
        assert st[key] is not None, f"{where}: {key} did not settle: {s['unsettled']}"
    assert s["unsettled"] is None, where
    assert s["final"]["distance_error_max"] <= res.config.metrics.formation_distance_tol, where
    # the paper's law has no collision avoidance: a close approach of point agents is said (the
    # configs' comments say where), and is the only warning an example may have
    others = [w for w in s["warnings"] if "came within" not in w]
    assert not others, (where, others)


def assert_ensemble_encircled(res, where: str) -> None:
    """Every member: both observers settled, the formation settled (computed from the recorded
    agents: the ensemble summary has no formation settling time), the final distance error
    within the tolerance."""
    from ti_encircle.results.metrics import formation_errors
    from ti_encircle.results.settling import formation_settling

    s = res.summary
    assert s["fraction_converged"] == 1.0, where
    for key in ("target_observer", "leader_observer"):
        assert s["settling_time"][key]["settled_fraction"] == 1.0, (where, key)
    mt, c = res.config.metrics, res.config.controller
    assert s["worst_final_distance_error"] <= mt.formation_distance_tol, where
    dwell = mt.dwell(res.config.integration.t_final)
    unsettled = []
    for b in range(res.size):
        f = formation_errors(res.target[b], res.agents[b], c.l, c.theta0, c.omega, res.t)
        if formation_settling(res.t, f, mt.formation_distance_tol, mt.formation_angle_tol_deg,
                              dwell) is None:
            unsettled.append(b)
    assert not unsettled, f"{where}: the formation of members {unsettled} did not settle"
    # the paper's law has no collision avoidance: a close approach of point agents is said (the
    # configs' comments say where), and is the only warning an example may have
    others = [w for w in s["warnings"] if "came within" not in w]
    assert not others, (where, others)


@pytest.mark.slow
@pytest.mark.parametrize("path", FEATURES, ids=lambda p: p.name)
def test_feature_config_ends_encircled(path):
    res = simulate(path)
    if res.config.ensemble is not None:
        assert_ensemble_encircled(res, path.name)
        assert res.size == res.config.ensemble.size
    else:
        assert_encircled(res, path.name)
    s, cfg = res.summary, res.config
    if path.name == "avoidance.yaml":
        col = s["collisions"]
        assert col["avoidance"] and col["steps"] == 0 and col["first_time"] is None
        assert col["min_distance"] > col["collision_distance"]
        # the same start without the safety push collides within its first seconds
        off = simulate(path, overrides=["safety=null", "integration.t_final=3.0"]).summary
        assert off["collisions"]["steps"] > 100 and not off["collisions"]["avoidance"]
    elif path.name == "maneuver.yaml":
        # the target flew its circle (it starts on it): centre R to the left of the +x heading
        circle = cfg.target.input.circle
        centre = np.array(cfg.target.p0) + np.array([0.0, circle.radius])
        assert np.hypot(*(res.target[:, :2] - centre).T) == pytest.approx(circle.radius, abs=1e-6)
    elif path.name == "rotation.yaml":
        c = cfg.controller
        want = math.degrees(c.theta0 + c.omega * float(res.t[-1])) % 360.0
        got = s["final"]["leader_angle_deg"] % 360.0
        assert abs((got - want + 180.0) % 360.0 - 180.0) < cfg.metrics.formation_angle_tol_deg
    elif path.name == "communication.yaml":
        comm = s["communication"]
        assert not comm["perfect"] and s["scheme"] == "explicit"
        assert comm["delivered_fraction"] == pytest.approx(1.0 - cfg.communication.loss.p, abs=0.01)
    elif path.name == "swarm_10k.yaml":
        assert res.n_followers >= 10_000 and s["scheme"] == "implicit"
