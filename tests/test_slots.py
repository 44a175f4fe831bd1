"""Slot assignment (issue 26, item 1; docs/collisions.md, "Slot assignment"):
``controller.slots: {assign: index | bearing}``.

``bearing`` gives the followers the slots in the order of their bearing about the target at t = 0,
from the leader's slot (ties by index); the problem's rotations of (19) follow, every member of an
ensemble from its own start; the results measure each agent against its own slot and
``summary.json`` records the permutation. Absent (or ``index``), every run is as before, bit for
bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError
from ti_encircle.problem.batch import batch_problem
from ti_encircle.problem.build import COS, SIN, build_problem
from ti_encircle.problem.slots import slot_order, slot_offsets, slots_summary
from ti_encircle.results import metrics
from ti_encircle.topology import build_topology

PAPER = "configs/paper.yaml"
SHORT = ["integration.t_final=0.3", "output.observer_components=false",
         "integration.scheme=explicit"]
BEARING = "controller.slots={assign: bearing}"


def _problem(extra=()):
    cfg = load_config(PAPER, SHORT + list(extra))
    return cfg, build_problem(cfg, build_topology(cfg))


def test_slot_order_sorts_by_bearing_from_the_leaders_slot():
    theta0 = 0.5
    # bearings (relative to theta0) 3.0, 0.1, 2.0, 0.1 (a tie: by index), 6.2
    rel = np.array([3.0, 0.1, 2.0, 0.1, 6.2])
    pos = np.vstack([[9.0, 9.0], np.column_stack([np.cos(theta0 + rel), np.sin(theta0 + rel)])
                     * np.array([[1.0], [2.0], [0.5], [3.0], [1.0]])])
    tgt = np.array([0.0, 0.0])
    slot_of = slot_order(pos + 1.5, tgt + 1.5, theta0)  # the target, not the origin, is the centre
    assert slot_of.dtype == np.int64
    np.testing.assert_array_equal(slot_of, [0, 4, 1, 3, 2, 5])
    # a follower just clockwise of the leader's slot is last, just counter-clockwise first
    s = slot_order(np.array([[1.0, 0.0], [math.cos(-1e-9), math.sin(-1e-9)],
                             [math.cos(1e-9), math.sin(1e-9)]]), [0.0, 0.0], 0.0)
    np.testing.assert_array_equal(s, [0, 2, 1])


def test_slots_summary_gives_the_permutation_both_ways():
    out = slots_summary([0, 3, 1, 2])
    assert out == {"assign": "bearing", "array": "timeseries.npz: slot_of",
                   "slot_of": [0, 3, 1, 2], "agent_in_slot": [0, 2, 3, 1]}
    from ti_encircle.problem.slots import SUMMARY_MAX_AGENTS

    big = slots_summary(np.arange(SUMMARY_MAX_AGENTS + 1))
    assert big == {"assign": "bearing", "array": "timeseries.npz: slot_of"}


def test_index_and_absent_are_bit_identical_and_bearing_rotates_the_slots():
    _, base = _problem()
    _, index = _problem(["controller.slots={assign: index}"])
    np.testing.assert_array_equal(base.params, index.params)
    assert base.slot_of is None and index.slot_of is None and base.slot_assign == "index"
    cfg, pb = _problem([BEARING])
    want = slot_order(pb.state0[0, :, :2], pb.target0[0], cfg.controller.theta0)
    np.testing.assert_array_equal(pb.slot_of, want[None])
    ang = 2 * math.pi * want / pb.n_agents
    np.testing.assert_array_equal(pb.params[0, :, COS], np.cos(ang))
    np.testing.assert_array_equal(pb.params[0, :, SIN], np.sin(ang))
    other = [c for c in range(pb.params.shape[2]) if c not in (COS, SIN)]
    np.testing.assert_array_equal(pb.params[..., other], base.params[..., other])
    # the identity assignment gives the index rotations bit for bit
    pb.slot_of = None
    from ti_encircle.problem.slots import slot_rotation

    c, s = slot_rotation(np.arange(pb.n_agents), pb.n_agents)
    np.testing.assert_array_equal(c, base.params[0, :, COS])
    np.testing.assert_array_equal(s, base.params[0, :, SIN])


def test_each_ensemble_member_takes_its_own_starts_bearings():
    cfg, pb = _problem([BEARING, "ensemble={size: 6, seed: 2, perturb: {follower_offset: 8.0}}"])
    ens = batch_problem(pb, cfg.ensemble)
    for b in range(6):
        want = slot_order(ens.state0[b, :, :2], ens.target0[b], cfg.controller.theta0)
        np.testing.assert_array_equal(ens.slot_of[b], want)
        np.testing.assert_array_equal(ens.params[b, :, COS],
                                      np.cos(2 * math.pi * want / pb.n_agents))
    assert len({tuple(s) for s in ens.slot_of}) > 1  # the members differ
    part = batch_problem(pb, cfg.ensemble, members=range(2, 5))  # a chunk: the same members
    np.testing.assert_array_equal(part.slot_of, ens.slot_of[2:5])
    np.testing.assert_array_equal(part.params, ens.params[2:5])


def test_bearing_with_a_dropout_is_refused_with_the_path():
    with pytest.raises(ConfigError) as exc:
        load_config(PAPER, SHORT + [BEARING, "communication={dropout: [{follower: 2, t: 0.1}]}"])
    assert any(e.startswith("controller.slots.assign: bearing cannot be combined with "
                            "communication.dropout") for e in exc.value.errors)
    with pytest.raises(ConfigError) as exc:
        load_config(PAPER, SHORT + ["controller.slots={assign: angle}"])
    assert any(e.startswith("controller.slots.assign") for e in exc.value.errors)


@pytest.fixture(scope="module")
def bearing_runs():
    """The paper's case with the followers' starts scrambled so that bearing differs from index,
    on both backends."""
    scramble = "followers.p0=[[3.0, -1.0], [-2.0, 2.5], [1.0, 3.0], [-1.5, -2.5]]"
    ov = SHORT + [scramble, BEARING]
    return simulate(PAPER, ov), simulate(PAPER, ov + ["integration.backend=numpy"])


def test_a_bearing_run_is_measured_against_its_own_slots(bearing_runs):
    ti_res, np_res = bearing_runs
    for res in bearing_runs:
        slot_of = res.slot_of
        assert slot_of is not None and sorted(slot_of) == list(range(5)) and slot_of[0] == 0
        assert list(slot_of) != list(range(5))  # the scramble changes the order
        c = res.config.controller
        f = res.formation
        want = metrics.wrap_to_pi(f["angle"] - (c.theta0 + slot_offsets(slot_of, 5))[None])
        np.testing.assert_allclose(f["slot_angle_error"], want, atol=1e-15)
        assert res.summary["slots"] == slots_summary(slot_of)
    np.testing.assert_array_equal(ti_res.slot_of, np_res.slot_of)
    for k in ("agents", "u", "target_obs_error", "leader_obs_error"):
        np.testing.assert_allclose(getattr(ti_res, k), getattr(np_res, k), rtol=0, atol=1e-9,
                                   err_msg=k)


def test_a_bearing_run_saves_and_loads_its_slots(bearing_runs, tmp_path):
    from ti_encircle.results.load import load

    res = bearing_runs[0]
    res.save(tmp_path / "run", figures=False)
    back = load(tmp_path / "run")
    np.testing.assert_array_equal(back.slot_of, res.slot_of)
    assert back.summary["final"] == res.summary["final"]


def test_an_ensemble_member_with_bearing_equals_its_single_run():
    ov = SHORT + [BEARING, "integration.launch=fused_loop"]
    ens = simulate(PAPER, ov + ["ensemble={size: 3, seed: 4, perturb: {follower_offset: 3.0}}"])
    b = 2
    start = np.asarray(ens.agents[b, 0, 1:, :2])
    single = simulate(PAPER, ov + ["followers.p0=" + str(start.tolist())])
    np.testing.assert_array_equal(ens.slot_of[b], single.slot_of)
    np.testing.assert_array_equal(ens.agents[b], single.agents)
    np.testing.assert_array_equal(ens.u[b], single.u)
    assert ens.summary["members"][b]["slots"] == single.summary["slots"]
    assert ens.summary["members"][b]["final"] == single.summary["final"]


def test_the_turning_rings_figure_draws_each_agent_against_its_own_slot():
    from ti_encircle.features.rotation.figures import plot_slot_angles

    res = simulate(PAPER, SHORT + [BEARING, "controller.omega=0.15", "integration.backend=numpy",
                                   "followers.p0=[[3.0, -1.0], [-2.0, 2.5], [1.0, 3.0], "
                                   "[-1.5, -2.5]]"])
    fig = plot_slot_angles(res.t, res.target, res.agents, res.config.controller.theta0, 0.15,
                           slot_of=res.slot_of)
    lines = fig.axes[0].get_lines()
    for i in range(5):
        want = np.degrees(res.config.controller.theta0 + 2 * math.pi * res.slot_of[i] / 5
                          + 0.15 * res.t)
        np.testing.assert_allclose(lines[2 * i + 1].get_ydata(), want, rtol=1e-12)
    assert "slot_angles" in res.plot()
