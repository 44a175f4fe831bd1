"""Feasibility checks (issue 26, item 3; docs/collisions.md, "Feasibility checks"): slots inside
the target's safety disk, slots closer than two radii, a start with pairs already in contact
(counted), the braking margin at the run's peak-speed bound; printed by ``validate``, listed in a
run's ``summary.json`` (``warnings`` and ``feasibility``), each ensemble member from its own start.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.features.proximity.config import proximity_spec, sections_of
from ti_encircle.features.proximity.feasibility import (braking_distance, decay_gain,
                                                         ring_warnings, start_contacts,
                                                         start_report, start_warnings)

PAPER = "configs/paper.yaml"
SHORT = ["integration.t_final=0.2", "integration.scheme=explicit",
         "output.observer_components=false"]
#: followers 1 and 2 0.05 m apart, follower 3 0.15 m from the target at the origin... (the paper's
#: target starts at (0, 0)): two pairs in contact with vehicle.radius 0.1
CLOSE = "followers.p0=[[3.0, 3.0], [3.05, 3.0], [0.15, 0.0], [-4.0, 1.0]]"


def _brute(p, tgt, dist, include_target):
    n = len(p)
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    count = int((d[np.triu_indices(n, 1)] < dist).sum())
    if include_target:
        count += int((np.hypot(*(p - tgt).T) < dist).sum())
    return count


@pytest.mark.parametrize("include_target", [True, False])
def test_start_contacts_counts_every_pair_closer_than_two_radii(include_target):
    rng = np.random.default_rng(5)
    p = rng.uniform(0.0, 4.0, size=(400, 2))
    p[7] = p[3] + [0.2, 0.0]  # exactly at the distance: not a contact (strictly closer)
    tgt = np.array([2.0, 2.0])
    count, best, pair = start_contacts(p, tgt, 0.2, include_target)
    assert count == _brute(p, tgt, 0.2, include_target) and count > 10
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1)) + np.eye(len(p)) * 9
    assert best == pytest.approx(min(d.min(), np.hypot(*(p - tgt).T).min() if include_target
                                     else 9.0))
    assert pair[0] < pair[1]
    assert start_contacts(np.array([[0.0, 0.0], [1.0, 0.0]]), tgt, 0.2) == (0, math.inf, (-1, -1))


def test_slots_inside_the_targets_safety_disk_warn():
    # the case: M = 4, slots 0.4 m apart (l = 0.318 m), d_s 0.25 + radius 0.1 = 0.35 m
    cfg = load_config(PAPER, SHORT + ["controller.l={slot_spacing: 0.4}", "vehicle={radius: 0.1}",
                                      "safety={radius: 0.25, gain: 20}"])
    sec = sections_of(cfg)
    w = ring_warnings(cfg.controller.l, 5, 0.1, sec.safety)
    assert len(w) == 1 and w[0].startswith("controller.l: the slots lie l = 0.3183 m from the "
                                           "target, inside its safety disk")
    assert "use controller.l > 0.35" in w[0]
    from ti_encircle.features.registry import config_warnings

    assert w[0] in config_warnings(cfg)  # validate and summary.json list it
    assert ring_warnings(0.36, 5, 0.1, sec.safety) == []
    # without avoidance: slots touching the target
    assert ring_warnings(0.15, 5, 0.1, None)[0].startswith("controller.l: the slots lie l = 0.15 m")
    assert ring_warnings(0.25, 5, 0.1, None) == []


def test_the_decay_gain_is_the_peak_speed_of_22():
    # (22) from e_p = 1 at rest, by its eigen-decomposition on a fine grid: its largest |e_v|
    k1, k2, k3 = 2.0, 3.0, 5.0
    lam, vec = np.linalg.eig(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-k1, -k2, -k3]]))
    coef = np.linalg.solve(vec, np.array([1.0, 0.0, 0.0]))
    t = np.linspace(0.0, 60.0, 600_001)
    e_v = (vec[1] * coef * np.exp(np.outer(t, lam))).sum(axis=1).real
    assert decay_gain(k1, k2, k3) == pytest.approx(np.abs(e_v).max(), rel=1e-4)
    assert braking_distance(2.0, 4.0, 5.0) == pytest.approx(2.0 ** 2 / 4.0 + 2 * 2.0 / 5.0)


def test_validate_prints_the_starts_contacts_and_the_braking_margin(capsys):
    from ti_encircle.cli.main import main

    sets = SHORT + [CLOSE, "vehicle={radius: 0.1}", "safety={radius: 0.25, gain: 2}"]
    assert main(["validate", PAPER] + [a for s in sets for a in ("--set", s)]) == 0
    out = capsys.readouterr().out
    assert ("WARNING: followers.p0: the start has 2 pairs already closer than two vehicle radii "
            "(0.2 m; closest 0.05 m)") in out
    # the braking margin is a note: a worst case (a head-on pair at the peak speed)
    assert "note: safety.radius: the braking margin d_s - 2 x vehicle.radius = 0.05 m" in out
    assert "WARNING: safety.radius: the braking margin" not in out
    # without the sections nothing is measured, nothing is said
    assert main(["validate", PAPER] + [a for s in SHORT + [CLOSE] for a in ("--set", s)]) == 0
    assert "already closer than two vehicle radii" not in capsys.readouterr().out


def test_a_run_keeps_its_starts_feasibility_in_the_summary():
    res = simulate(PAPER, SHORT + [CLOSE, "vehicle={radius: 0.1}", "integration.backend=numpy"])
    fea = res.summary["feasibility"]
    assert fea["start_pairs_in_contact"] == 2 and fea["start_closest"] == pytest.approx(0.05)
    assert fea["recorded_peak_speed"] > 0 and fea["peak_speed_bound"] > 0
    assert "braking_margin" not in fea  # no avoidance, no braking
    res = simulate(PAPER, SHORT + [CLOSE, "vehicle={radius: 0.1}", "integration.backend=numpy",
                                   "safety={radius: 0.25, gain: 2}"])
    fea = res.summary["feasibility"]
    assert fea["braking_margin"] == pytest.approx(0.05)
    assert fea["braking_speed"] == max(fea["peak_speed_bound"], fea["recorded_peak_speed"])
    assert fea["braking_distance"] == pytest.approx(
        braking_distance(fea["braking_speed"], 2.0, 5.6956))
    assert fea["braking_notes"][0].startswith("safety.radius: the braking margin")
    assert not any("braking margin" in w for w in res.summary["warnings"])
    assert any(w.startswith("followers.p0: the start has 2 pairs") for w in res.summary["warnings"])
    assert res.summary["collisions"]["first_time"] == 0.0  # what the warning says


def test_each_ensemble_member_is_checked_at_its_own_start():
    ov = SHORT + ["vehicle={radius: 0.1}", "followers.p0=[[3.0, 3.0], [3.25, 3.0], [-3, 1], [-4, 1]]",
                  "ensemble={size: 4, seed: 3, perturb: {follower_offset: 0.2}}"]
    ens = simulate(PAPER, ov)
    cfg = ens.config
    spec = proximity_spec(cfg)
    counts = []
    for b in range(4):
        rep = start_report(cfg, spec, ens.agents[b, 0, :, :2], ens.target[b, 0])
        got = dict(ens.summary["members"][b]["feasibility"])
        assert got.pop("recorded_peak_speed") > 0 and got == rep
        counts.append(rep["start_pairs_in_contact"])
    assert any(c > 0 for c in counts)
    warned = [w for w in ens.summary["warnings"] if "already closer than two vehicle radii" in w]
    assert len(warned) == min(3, sum(c > 0 for c in counts))
    for w in warned:
        assert " of member " in w
    assert start_warnings(cfg, None, None, None) == []  # no proximity measured: nothing
