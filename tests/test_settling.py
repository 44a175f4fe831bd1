"""Honest settling times: a minimum dwell before t_final, the formation's settling time, and the
one-line diagnosis of an unsettled run (docs/model.md, "Metrics")."""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError
from ti_encircle.results.metrics import settling_time
from ti_encircle.results.settling import formation_settling, settling_from_last_exceed

# explicit Euler on the paper scenario (its kernels compile once per session)
EXPLICIT = ["integration.scheme=explicit"]


def test_below_tolerance_only_at_the_last_sample_is_null():
    t = np.linspace(0.0, 30.0, 301)
    err = np.full(301, 1.0)
    err[-1] = 1e-3  # below the tolerance only at t_final
    assert settling_time(t, err, 1e-2, min_dwell=3.0) is None
    assert settling_time(t, err, 1e-2, min_dwell=1e-6) is None  # any positive dwell
    # the step-exact form: above until the last step, below only at t_final
    assert settling_from_last_exceed(299_999, 300_000, 1e-4, min_dwell=3.0) is None
    assert settling_from_last_exceed(299_999, 300_000, 1e-4, min_dwell=1e-9) is None
    # the rule without a dwell (kept for callers that ask for it) reports t_final
    assert settling_from_last_exceed(299_999, 300_000, 1e-4) == pytest.approx(30.0)


def test_dwell_boundary():
    t = np.arange(0, 101) * 0.1  # 0 .. 10 s
    err = np.where(t < 7.0 - 1e-9, 1.0, 0.0)  # below from t = 7 s: a dwell of 3 s
    assert settling_time(t, err, 0.5, min_dwell=3.0) == pytest.approx(7.0)
    assert settling_time(t, err, 0.5, min_dwell=3.05) is None
    # steps: last above at step 69 of 100 (dt = 0.1): settles at 7 s with 3 s to spare
    assert settling_from_last_exceed(69, 100, 0.1, min_dwell=3.0) == pytest.approx(7.0)
    assert settling_from_last_exceed(70, 100, 0.1, min_dwell=3.0) is None
    assert settling_from_last_exceed(-1, 100, 0.1, min_dwell=3.0) == 0.0
    assert settling_from_last_exceed(100, 100, 0.1, min_dwell=0.0) is None


def test_formation_settling_needs_distance_and_angle():
    t = np.arange(0, 11) * 1.0
    dist = np.zeros((11, 3))
    ang = np.zeros((11, 3))
    dist[:4, 1] = 0.2        # distance within 0.05 m from t = 4 s
    ang[:6, 2] = np.radians(5.0)  # angle within 1 deg from t = 6 s
    f = {"distance_error": dist, "slot_angle_error": ang}
    assert formation_settling(t, f, 0.05, 1.0, min_dwell=1.0) == 6.0
    assert formation_settling(t, f, 0.5, 1.0, min_dwell=1.0) == 6.0   # the angle decides
    assert formation_settling(t, f, 0.05, 10.0, min_dwell=1.0) == 4.0  # the distance decides
    assert formation_settling(t, f, 0.05, 1.0, min_dwell=4.5) is None  # 4 s of dwell only


def test_min_dwell_is_configurable_and_checked(configs_dir):
    cfg = load_config(configs_dir / "paper.yaml")
    assert cfg.metrics.min_dwell == "auto" and cfg.metrics.dwell(30.0) == pytest.approx(3.0)
    cfg = load_config(configs_dir / "paper.yaml", ["metrics.min_dwell=0.5"])
    assert cfg.metrics.dwell(30.0) == 0.5
    with pytest.raises(ConfigError, match="metrics.min_dwell: 30 s is not shorter"):
        load_config(configs_dir / "paper.yaml", ["metrics.min_dwell=30"])


def test_summary_holds_the_dwell_and_the_formation(configs_dir):
    res = simulate(configs_dir / "paper.yaml", overrides=[*EXPLICIT, "integration.dt=1e-4",
                                                           "integration.record_interval=100"])
    s = res.summary
    assert s["min_dwell"] == pytest.approx(3.0)
    st = s["settling_time"]
    assert 0.4 < st["target_observer"] < 0.5 and 10.5 < st["leader_observer"] < 11.5
    assert st["leader_observer"] < st["formation"] < 27.0  # the followers track the observers
    assert s["unsettled"] is None
    # a dwell longer than what is left after the formation settles makes it null, nothing else
    res2 = simulate(configs_dir / "paper.yaml", overrides=[
        *EXPLICIT, "integration.dt=1e-4", "integration.record_interval=100",
        f"metrics.min_dwell={30.0 - st['formation'] + 0.5}"])
    st2 = res2.settling_time
    assert st2["formation"] is None and st2["leader_observer"] == st["leader_observer"]
    assert res2.summary["unsettled"].startswith("unsettled: formation")
    assert "horizon too short" in res2.summary["unsettled"]


def test_unsettled_says_why(configs_dir):
    # the leader observer with kappa = 0.5 i, stopped at 5 s: gains too low for the leader's input
    res = simulate(configs_dir / "paper.yaml", overrides=[*EXPLICIT, "integration.dt=1e-4",
                                                           "integration.t_final=5"])
    line = res.summary["unsettled"]
    assert res.settling_time["leader_observer"] is None
    assert "leader observer (16): gains too low for the leader's input" in line
    assert "raise observers.leader.kappa" in line and "\n" not in line
    # explicit Euler at dt = 1e-3: the band (about 3e-2) is above the tolerance
    res = simulate(configs_dir / "paper.yaml", overrides=[*EXPLICIT, "integration.t_final=10",
                                                           "integration.record_interval=10"])
    assert res.settling_time["target_observer"] is None
    assert "target observer (9): explicit Euler's chattering band" in res.summary["unsettled"]
    assert res.summary["warnings"] and "integration.scheme: implicit" in res.summary["warnings"][0]
    # a horizon too short for the target observer (kappa high enough for the leader's)
    res = simulate(configs_dir / "paper.yaml", overrides=[
        *EXPLICIT, "integration.dt=1e-5", "integration.t_final=0.3", "integration.record_interval=100"])
    assert res.settling_time["target_observer"] is None
    assert "target observer (9)" in res.summary["unsettled"]
    assert "horizon too short" in res.summary["unsettled"].split(";")[0]
