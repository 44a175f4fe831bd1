"""The paper scenario (section 5 of the paper, completed by docs/model.md) reproduces the paper's claims."""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle.results.metrics import formation_errors


@pytest.mark.parametrize("name", ["paper.yaml", "paper_line.yaml"])
def test_observers_settle_well_inside_the_fixed_time_bounds(paper_runs, name):
    res = paper_runs(name)
    tol = res.config.metrics.settle_tol
    st = res.settling_time
    assert st["target_observer"] is not None and st["leader_observer"] is not None
    # "well before T1max and T2max": within a third of the printed bounds (T1 about 38-58 s).
    assert st["target_observer"] < res.t1_max / 3
    assert st["leader_observer"] < res.t2_max / 3
    # docs/model.md: the target observer settles in about half a second, the leader's about 11 s in.
    assert 0.1 < st["target_observer"] < 1.0
    assert 5.0 < st["leader_observer"] < 20.0
    # ... and stay below: every recorded sample after the settling time is below the tolerance.
    after_t = res.t >= st["target_observer"]
    after_l = res.t >= st["leader_observer"]
    assert res.target_obs_error[after_t].max() < tol
    assert res.leader_obs_error[after_l].max() < tol
    # Before settling it was above (the settling time is not trivially 0).
    assert res.target_obs_error[0].max() > tol and res.leader_obs_error[0].max() > tol


@pytest.mark.parametrize("name", ["paper.yaml", "paper_line.yaml"])
def test_encirclement_at_30_s(paper_runs, name):
    res = paper_runs(name)
    assert res.t[-1] == pytest.approx(30.0)
    fin = res.summary["final"]
    assert fin["distance_error_max"] < 2e-2
    assert abs(fin["leader_angle_deg"] - 36.0) < 0.1
    assert fin["neighbour_slot_spacing_error_max_deg"] < 0.5
    assert fin["velocity_error_max"] < 1e-2
    assert fin["acceleration_error_max"] < 1e-2
    # Check the spacing directly from the final positions, independently of the metrics module.
    p = res.agents[-1, :, :2] - res.target[-1, :2]
    ang = np.degrees(np.arctan2(p[:, 1], p[:, 0]))
    gaps = (np.diff(np.append(ang, ang[0] + 360.0)) + 360.0) % 360.0
    np.testing.assert_allclose(gaps, 72.0, atol=0.5)
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 2.0, atol=2e-2)


def test_bounds_and_spectrum_as_notes(paper_runs):
    ring, line = paper_runs("paper.yaml"), paper_runs("paper_line.yaml")
    assert ring.summary["lambda_min_H"] == pytest.approx(0.1864, abs=1e-4)
    assert line.summary["lambda_min_H"] == pytest.approx(0.1206, abs=1e-4)
    assert ring.t1_max == pytest.approx(37.8, abs=0.05) and ring.t2_max == pytest.approx(75.6, abs=0.1)
    assert line.t1_max == pytest.approx(58.4, abs=0.1) and line.t2_max == pytest.approx(116.9, abs=0.1)


def test_printed_plus_r_erratum_misses_the_ring(paper_runs):
    """docs/model.md erratum 2: with the printed +r of (16) the followers park tens of metres away."""
    bad = paper_runs("paper.yaml", "observers.leader.printed_plus_r=true")
    good = paper_runs("paper.yaml")
    dist = np.abs(formation_errors(bad.target, bad.agents, 2.0, np.pi / 5)["distance_error"][-1])
    assert dist[0] < 2e-2  # the leader itself is on its slot (it does not use the observer)
    assert dist[1:].min() > 10.0  # every follower misses the ring by more than 10 m
    assert bad.settling_time["leader_observer"] is None
    # the estimate settles on a wrong equilibrium: leader acceleration estimated in the hundreds
    assert np.abs(bad.final_state[1:, 16:18]).max() > 50.0
    assert good.summary["final"]["distance_error_max"] < 2e-2


def test_collision_free_is_not_claimed(paper_runs):
    """docs/model.md: agents pass within about 0.1 m during the transient (no collision avoidance)."""
    res = paper_runs("paper.yaml")
    assert 0.0 < res.summary["min_inter_agent_distance"] < 0.5
