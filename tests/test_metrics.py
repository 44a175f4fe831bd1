"""Tests of ti_encircle.results.metrics on hand-made arrays with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ti_encircle.results.metrics import (final_metrics, formation_errors, min_inter_agent_distance,
                                         settling_time, slot_angles, wrap_to_pi)

L = 2.0
THETA0 = math.pi / 5


def ring_run(n_agents=5, n_samples=4, l=L, theta0=THETA0, target_v=(0.5, 0.2), target_a=(0.1, -0.3),
             rotate=0.0, radius_offset=0.0):
    """A run with every agent exactly on its slot of a ring moving with the target.

    Agents share the target's velocity and acceleration. ``rotate`` turns the whole formation by
    that angle (rad) and ``radius_offset`` adds to every agent's distance (m).
    """
    t = np.linspace(0.0, 3.0, n_samples)
    target = np.zeros((n_samples, 6))
    target[:, 0] = 1.0 + target_v[0] * t
    target[:, 1] = -2.0 + target_v[1] * t
    target[:, 2:4] = target_v
    target[:, 4:6] = target_a
    ang = slot_angles(theta0, n_agents) + rotate
    agents = np.zeros((n_samples, n_agents, 6))
    agents[..., 0] = target[:, None, 0] + (l + radius_offset) * np.cos(ang)
    agents[..., 1] = target[:, None, 1] + (l + radius_offset) * np.sin(ang)
    agents[..., 2:6] = target[:, None, 2:6]
    return t, target, agents


def test_wrap_to_pi_range_and_values():
    x = np.array([0.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 2 * math.pi,
                  0.1 - 2 * math.pi])
    w = wrap_to_pi(x)
    assert np.all(w > -math.pi) and np.all(w <= math.pi)
    np.testing.assert_allclose(w, [0.0, math.pi, math.pi, math.pi, math.pi, 0.0, 0.1], atol=1e-12)


def test_slot_angles():
    np.testing.assert_allclose(slot_angles(0.5, 4), 0.5 + np.array([0, 0.5, 1.0, 1.5]) * math.pi)


@pytest.mark.parametrize("n_agents", [1, 2, 5, 7])
def test_agents_on_the_ring_have_zero_errors(n_agents):
    _, target, agents = ring_run(n_agents=n_agents)
    err = formation_errors(target, agents, L, THETA0)
    assert set(err) == {"distance_error", "angle", "slot_angle_error", "velocity_error",
                        "acceleration_error"}
    for key, value in err.items():
        assert value.shape == (4, n_agents), key
    for key in ("distance_error", "slot_angle_error", "velocity_error", "acceleration_error"):
        np.testing.assert_allclose(err[key], 0.0, atol=1e-12, err_msg=key)
    np.testing.assert_allclose(err["angle"], wrap_to_pi(slot_angles(THETA0, n_agents))[None, :]
                               * np.ones((4, 1)), atol=1e-12)
    fm = final_metrics(target, agents, L, THETA0)
    assert set(fm) == {"distance_error_max", "slot_angle_error_max_deg", "leader_angle_deg",
                       "neighbour_slot_spacing_error_max_deg", "velocity_error_max",
                       "acceleration_error_max"}
    assert all(type(v) is float for v in fm.values())
    json.dumps(fm)
    for key in ("distance_error_max", "slot_angle_error_max_deg",
                "neighbour_slot_spacing_error_max_deg", "velocity_error_max",
                "acceleration_error_max"):
        assert fm[key] == pytest.approx(0.0, abs=1e-9), key
    assert fm["leader_angle_deg"] == pytest.approx(36.0)


def test_known_offsets_give_known_errors():
    _, target, agents = ring_run(n_agents=4, radius_offset=0.3, rotate=math.radians(10.0))
    agents = agents.copy()
    agents[:, 2, 2] += 0.3  # follower 2: velocity off by (0.3, 0.4) -> 0.5
    agents[:, 2, 3] += 0.4
    agents[:, 3, 4] -= 1.2  # follower 3: acceleration off by (-1.2, 0.5) -> 1.3
    agents[:, 3, 5] += 0.5
    err = formation_errors(target, agents, L, THETA0)
    np.testing.assert_allclose(err["distance_error"], 0.3, atol=1e-12)
    np.testing.assert_allclose(err["slot_angle_error"], math.radians(10.0), atol=1e-12)
    np.testing.assert_allclose(err["velocity_error"][:, [0, 1, 3]], 0.0, atol=1e-12)
    np.testing.assert_allclose(err["velocity_error"][:, 2], 0.5, atol=1e-12)
    np.testing.assert_allclose(err["acceleration_error"][:, 3], 1.3, atol=1e-12)
    fm = final_metrics(target, agents, L, THETA0)
    assert fm["distance_error_max"] == pytest.approx(0.3)
    assert fm["slot_angle_error_max_deg"] == pytest.approx(10.0)
    assert fm["leader_angle_deg"] == pytest.approx(46.0)
    # a common rotation keeps the neighbour spacing exact
    assert fm["neighbour_slot_spacing_error_max_deg"] == pytest.approx(0.0, abs=1e-9)
    assert fm["velocity_error_max"] == pytest.approx(0.5)
    assert fm["acceleration_error_max"] == pytest.approx(1.3)


def test_negative_distance_error_and_single_agent_displaced():
    _, target, agents = ring_run(n_agents=5)
    agents = agents.copy()
    # pull follower 1 halfway to the target and turn it by +20 deg about the target
    ang = THETA0 + 2 * math.pi / 5 + math.radians(20.0)
    agents[:, 1, 0] = target[:, 0] + 1.0 * math.cos(ang)
    agents[:, 1, 1] = target[:, 1] + 1.0 * math.sin(ang)
    err = formation_errors(target, agents, L, THETA0)
    np.testing.assert_allclose(err["distance_error"][:, 1], -1.0, atol=1e-12)
    fm = final_metrics(target, agents, L, THETA0)
    assert fm["distance_error_max"] == pytest.approx(1.0)
    assert fm["slot_angle_error_max_deg"] == pytest.approx(20.0)
    # spacings 0->1 is 72+20, 1->2 is 72-20: both 20 deg off
    assert fm["neighbour_slot_spacing_error_max_deg"] == pytest.approx(20.0)


def test_angle_wrapping_across_pi():
    # slot of agent 0 at 179 deg; the agent sits at -179 deg: error +2 deg, not -358 deg
    theta0 = math.radians(179.0)
    target = np.zeros((1, 6))
    agents = np.zeros((1, 2, 6))
    a0 = math.radians(-179.0)
    agents[0, 0, :2] = [L * math.cos(a0), L * math.sin(a0)]
    a1 = math.radians(-1.0 + 2.0)  # slot of agent 1 is 179 + 180 = 359 deg = -1 deg; sits at +1
    agents[0, 1, :2] = [L * math.cos(a1), L * math.sin(a1)]
    err = formation_errors(target, agents, L, theta0)
    np.testing.assert_allclose(np.degrees(err["slot_angle_error"][0]), [2.0, 2.0], atol=1e-9)
    fm = final_metrics(target, agents, L, theta0)
    assert fm["leader_angle_deg"] == pytest.approx(-179.0)
    assert fm["slot_angle_error_max_deg"] == pytest.approx(2.0)
    # N = 2: spacing is 180 deg both ways; -180 and 180 are the same spacing
    assert fm["neighbour_slot_spacing_error_max_deg"] == pytest.approx(0.0, abs=1e-9)


def test_leader_angle_at_180_is_plus_180():
    target = np.zeros((1, 6))
    agents = np.zeros((1, 1, 6))
    agents[0, 0, :2] = [-L, -0.0]  # atan2(-0.0, -2) = -pi; reported as +180
    fm = final_metrics(target, agents, L, math.pi)
    assert fm["leader_angle_deg"] == 180.0
    assert fm["slot_angle_error_max_deg"] == pytest.approx(0.0, abs=1e-12)


def test_final_metrics_uses_last_sample_only():
    _, target, agents = ring_run(n_agents=3)
    agents = agents.copy()
    agents[0, :, 0] += 5.0  # a large error at the first sample only
    fm = final_metrics(target, agents, L, THETA0)
    assert fm["distance_error_max"] == pytest.approx(0.0, abs=1e-12)


def test_formation_errors_shape_checks():
    with pytest.raises(ValueError, match="target"):
        formation_errors(np.zeros((3, 4)), np.zeros((3, 2, 6)), L, THETA0)
    with pytest.raises(ValueError, match="agents"):
        formation_errors(np.zeros((3, 6)), np.zeros((3, 6)), L, THETA0)
    with pytest.raises(ValueError, match="samples"):
        formation_errors(np.zeros((3, 6)), np.zeros((4, 2, 6)), L, THETA0)


# ---- settling_time ---------------------------------------------------------------------------

T5 = np.array([0.0, 0.5, 1.0, 1.5, 2.0])


def test_settling_never_above_is_t0():
    assert settling_time(T5, np.zeros(5), 1e-2) == 0.0
    assert settling_time(T5 + 3.0, np.full(5, 1e-2), 1e-2) == 3.0  # equal to tol is settled


def test_settling_last_above_is_none():
    assert settling_time(T5, [1.0, 0.0, 0.0, 0.0, 0.5], 1e-2) is None
    assert settling_time(T5, np.ones(5), 1e-2) is None


def test_settling_dips_and_returns():
    # dips below at 0.5, back above at 1.0, then stays below from 1.5
    err = np.array([1.0, 1e-3, 0.2, 1e-3, 1e-4])
    assert settling_time(T5, err, 1e-2) == 1.5
    assert type(settling_time(T5, err, 1e-2)) is float


def test_settling_two_dimensional_uses_max_over_last_axis():
    err = np.zeros((5, 3))
    err[0, :] = 1.0
    err[2, 1] = 0.5  # only follower 2 is above at t = 1.0
    assert settling_time(T5, err, 1e-2) == 1.5
    err[4, 2] = 0.02
    assert settling_time(T5, err, 1e-2) is None


def test_settling_nan_counts_as_above():
    assert settling_time(T5, [1.0, np.nan, 0.0, 0.0, 0.0], 1e-2) == 1.0
    assert settling_time(T5, [0.0, 0.0, 0.0, 0.0, np.nan], 1e-2) is None


def test_settling_shape_mismatch():
    with pytest.raises(ValueError):
        settling_time(T5, np.zeros(4), 1e-2)


# ---- min_inter_agent_distance ----------------------------------------------------------------

def brute_force_min(agents):
    pos = agents[..., :2]
    best = (np.inf, -1, None)
    for k in range(pos.shape[0]):
        d = np.linalg.norm(pos[k][:, None, :] - pos[k][None, :, :], axis=-1)
        d[np.diag_indices_from(d)] = np.inf
        i, j = np.unravel_index(np.argmin(d), d.shape)
        if d[i, j] < best[0]:
            best = (float(d[i, j]), k, (min(i, j), max(i, j)))
    return best


@pytest.mark.parametrize("n_agents", [2, 7, 64, 65, 200])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_min_distance_matches_brute_force(n_agents, seed):
    rng = np.random.default_rng(seed)
    agents = rng.normal(scale=5.0, size=(12, n_agents, 6))
    value, k, pair = min_inter_agent_distance(agents)
    ref_value, ref_k, ref_pair = brute_force_min(agents)
    assert value == pytest.approx(ref_value, rel=1e-12)
    assert k == ref_k
    assert pair == tuple(int(x) for x in ref_pair)
    assert type(value) is float and type(k) is int
    assert all(type(x) is int for x in pair) and pair[0] < pair[1]


@pytest.mark.parametrize("n_agents", [10, 200])
def test_min_distance_coincident_agents_and_leader(n_agents):
    rng = np.random.default_rng(3)
    agents = rng.uniform(-50, 50, size=(5, n_agents, 6))
    agents[3, n_agents - 1, :2] = agents[3, 0, :2]  # last follower on top of the leader
    value, k, pair = min_inter_agent_distance(agents)
    assert value == 0.0 and k == 3 and pair == (0, n_agents - 1)


def test_min_distance_accepts_positions_only_and_rejects_bad_input():
    pos = np.array([[[0.0, 0.0], [3.0, 4.0], [10.0, 0.0]]])
    assert min_inter_agent_distance(pos) == (5.0, 0, (0, 1))
    with pytest.raises(ValueError):
        min_inter_agent_distance(np.zeros((3, 1, 6)))
    bad = np.zeros((2, 3, 6))
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="sample 1"):
        min_inter_agent_distance(bad)


def test_min_distance_large_swarm_kdtree():
    # a few samples of a 20,000-agent swarm; the answer is planted
    rng = np.random.default_rng(4)
    agents = np.zeros((3, 20_000, 6))
    agents[..., :2] = rng.uniform(-1000, 1000, size=(3, 20_000, 2))
    agents[2, 12_345, :2] = agents[2, 777, :2] + [1e-7, 0.0]
    value, k, pair = min_inter_agent_distance(agents)
    assert value == pytest.approx(1e-7, rel=1e-6)
    assert k == 2 and pair == (777, 12_345)
