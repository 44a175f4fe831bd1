"""Follower dropout in whole runs (issue 13, ``communication.dropout``).

The paper's scenario (4 followers on the ring 1-2-3-4-1, follower 1 pinned), explicit scheme,
shortened; everything is seeded, so every test is deterministic.
"""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from test_comm_run import ARRAYS, NOISY_LOSSY, _problem, _raw, _same, _taichi
from ti_encircle.backends.numpy.driver import run_reference_raw
from ti_encircle import simulate
from ti_encircle.config import validate_config
from ti_encircle.features.dropout.spec import NEVER, dropout_spec
from ti_encircle.errors import ConfigError
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology

#: Followers 2 and 4 leave the ring at t = 0.2 s: 1 and 3 are no longer linked, 3 is cut off.
SPLIT = {"dropout": [{"follower": 2, "t": 0.2}, {"follower": 4, "t": 0.2}]}


def test_a_dropout_that_disconnects_the_graph_is_reported_with_time_and_followers(tmp_path):
    from ti_encircle.cli.main import format_summary
    from ti_encircle.simulation import simulate

    res = simulate(validate_config(_raw(SPLIT, t_final=0.4)))
    d = res.summary["communication"]["dropout"]
    assert d["dropped"] == 2 and d["slots"] == "kept" and not d["assumption_2_1_held"]
    (ev,) = d["events"]
    assert ev["t"] == pytest.approx(0.2) and ev["followers"] == [2, 4]
    assert not ev["connected"] and not ev["pinned"] and ev["cut_off"] == [3]
    assert ev["components"] == 2 and ev["lambda_min_h"] == 0.0 and ev["remaining"] == 2
    assert d["first_break"] == {"t": ev["t"], "connected": False, "cut_off": [3], "components": 2}
    res.save(tmp_path, figures=False)
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["communication"]["dropout"]["events"][0]["cut_off"] == [3]
    text = format_summary(res.summary)
    assert "t = 0.2 s: follower 2, 4 dropped, 2 left, graph DISCONNECTED; followers cut off " \
           "from the leader: 3" in text
    # the links are gone: 9 live links (ring both ways + the pin) for 200 steps, then 1's pin
    assert res.summary["communication"]["packets"]["sent"] == 9 * 200 + 1 * 200


def test_a_dropout_that_keeps_the_graph_connected_and_pinned_says_so():
    from ti_encircle.cli.main import format_summary
    from ti_encircle.simulation import simulate

    res = simulate(validate_config(_raw({"dropout": [{"follower": 3, "t": 0.1}]}, t_final=0.2)))
    d = res.summary["communication"]["dropout"]
    assert d["assumption_2_1_held"] and d["first_break"] is None
    assert d["events"][0]["connected"] and d["events"][0]["lambda_min_h"] > 0
    assert "follower 3 dropped, 3 left, graph connected and pinned" in format_summary(res.summary)


def test_a_dropped_follower_is_removed_from_h():
    """Dropping follower 4 of the ring 1-2-3-4-1 at t = 0 leaves the path 1-2-3: with the same
    gains and initial states the observers of followers 1..3 are those of a run on that path, bit
    for bit (same neighbour sums in the same order; both runs take one sub-step per step)."""
    def raw(n, topo, comm):
        r = _raw(comm, t_final=1.0)
        r["followers"] = {"count": n,
                          "p0": [[4.0, 1.0], [-2.0, -4.0], [1.0, 4.5], [-4.5, -1.5]][:n]}
        r["topology"] = topo
        r["observers"]["target"] = {"alpha": 2.0, "beta": 1.0}
        r["observers"]["leader"] = {"gamma": 1.0, "kappa": 0.5, "printed_plus_r": False}
        return r

    ring = _problem(raw(4, {"kind": "ring", "pinned": [1]}, {"dropout": [{"follower": 4, "t": 0}]}))
    path = _problem(raw(3, {"kind": "path", "pinned": [1]}, None))
    a, b = _taichi(ring), _taichi(path)
    assert a.stats.substeps_max[0] == b.stats.substeps_max[0] == 1
    assert np.array_equal(a.final_state[0, 1:4, 6:18], b.final_state[0, 1:4, 6:18])
    c = run_reference_raw(ring)
    assert np.max(np.abs(c.final_state[0, 1:4, 6:18] - b.final_state[0, 1:4, 6:18])) <= 1e-12
    # and the dropped follower is left out of the observer metrics from its dropout on
    assert not np.any(a.target_obs_error[0, :, 3]) and not np.any(c.target_obs_error[0, :, 3])


@pytest.mark.parametrize("comm", [SPLIT, {**NOISY_LOSSY, "delay": 0.003, **SPLIT}],
                         ids=["dropout", "noisy-lossy-delayed-dropout"])
def test_taichi_equals_numpy_on_a_dropout_run(comm):
    """Both launches bit for bit, the reference to rounding (the argument and bound of
    tests/test_comm_run.py::test_taichi_equals_numpy_on_a_noisy_lossy_run)."""
    pb = _problem(_raw(comm, t_final=0.5))
    a, c, b = _taichi(pb), _taichi(pb, "per_step"), run_reference_raw(pb)
    assert _same(a, c) and np.array_equal(a.links, c.links)
    assert np.array_equal(a.links[0], b.links[0]) and np.array_equal(a.links[1], b.links[1])
    for k in ARRAYS:
        assert np.max(np.abs(getattr(a, k) - getattr(b, k))) <= 1e-9, k
    kept = _taichi(_problem(_raw({k: v for k, v in comm.items() if k != "dropout"} or None,
                                 t_final=0.5)))
    assert np.max(np.abs(kept.final_state[0, 1:] - a.final_state[0, 1:])) > 1e-3  # it acted


def test_reassign_spreads_the_remaining_followers_evenly_over_the_ring():
    """Follower 2 of 4 drops out at t = 0. Kept slots: 1, 3, 4 stay at theta0 + 2 pi i / 5
    (theta0 = 36 deg: 108, 252, 324 deg); reassigned, the r-th remaining one goes to
    theta0 + 2 pi r / 4 (126, 216, 306 deg). After 15 s every remaining follower is within 5 deg of its slot (the
    explicit scheme's chattering, about 3 deg here), and the two sets are 18 deg apart."""
    cfg_raw = lambda re: _raw({"dropout": {"events": [{"follower": 2, "t": 0.0}],  # noqa: E731
                                           "reassign": re}}, t_final=15.0)
    spec = dropout_spec(validate_config(cfg_raw(True)).communication, 4, 1e-3, 15.0)
    ((k, co, si),) = spec.slot_changes(0)
    ang = np.degrees(np.arctan2(si, co)) % 360
    assert k == 0 and np.allclose(ang[[0, 1, 3, 4]], [0, 90, 180, 270])
    for re, want in ((False, [108, 252, 324]), (True, [126, 216, 306])):
        pb = _problem(cfg_raw(re))
        params0 = pb.params.copy()
        run = _taichi(pb)
        assert np.array_equal(pb.params, params0)  # the problem is left as it was
        p = run.final_state[0, [1, 3, 4], 0:2] - run.final_target[0, 0:2]
        got = np.degrees(np.arctan2(p[:, 1], p[:, 0])) % 360
        assert np.max(np.abs(got - want)) < 5.0, (re, got)
    # mid-run (the fused launch stops at the change), both launches and the reference
    pb = _problem(_raw({"dropout": {"events": [{"follower": 2, "t": 0.5}, {"follower": 3,
                                                                         "t": 0.75}],
                                    "reassign": True}}, t_final=1.0))
    a, c, b = _taichi(pb), _taichi(pb, "per_step"), run_reference_raw(pb)
    assert _same(a, c)
    for k_ in ARRAYS:
        assert np.max(np.abs(getattr(a, k_) - getattr(b, k_))) <= 1e-9, k_
    kept = _taichi(_problem(_raw({"dropout": [{"follower": 2, "t": 0.5}, {"follower": 3,
                                                                          "t": 0.75}]},
                                 t_final=1.0)))
    assert np.max(np.abs(kept.final_state[0, :, 0:2] - a.final_state[0, :, 0:2])) > 1e-3


def test_random_dropout_members_draw_independent_reproducible_failures():
    """{rate, seed}: member b of an ensemble fails as the single run with stream member b, also
    when the ensemble is split into chunks; members differ; the summary reports every member."""
    from ti_encircle.problem.batch import batch_problem

    raw = _raw({"dropout": {"rate": 1.0, "seed": 4}}, t_final=0.5)
    raw["ensemble"] = {"size": 4}
    cfg = validate_config(raw)
    pb = build_problem(cfg, build_topology(cfg))
    steps = pb.comm.drop_steps(4, pb.n_agents)
    assert np.all(steps[:, 0] == NEVER) and len({tuple(r) for r in steps}) == 4  # independent
    assert np.array_equal(steps, pb.comm.drop_steps(4, pb.n_agents))  # reproducible
    ens = _taichi(batch_problem(pb, cfg.ensemble))
    for b in (1, 3):
        one = _taichi(replace(pb, comm=pb.comm.for_members(b)))
        assert np.array_equal(one.final_state[0], ens.final_state[b])
    chunk = _taichi(batch_problem(pb, cfg.ensemble, members=range(2, 4)))
    assert np.array_equal(chunk.final_state, ens.final_state[2:4])
    from ti_encircle.simulation import simulate

    from ti_encircle.results.ensemble import format_ensemble_summary

    summary = simulate(cfg).summary
    d = summary["communication"]["dropout"]
    assert d["members"] == 4 and len(d["per_member"]) == 4 and d["form"] == "random"
    broken = sum(not m["assumption_2_1_held"] for m in d["per_member"])
    assert d["members_assumption_2_1_broken"] == broken
    assert f"Assumption 2.1 broken in {broken} of 4 members" in format_ensemble_summary(summary)
    n = [m["dropped"] for m in d["per_member"]]
    assert n == [int(np.sum(r < NEVER)) for r in steps]
    assert d["dropped"]["mean"] == pytest.approx(np.mean(n))


def test_random_dropout_count_matches_the_exponential_law():
    """M (1 - e^(-lambda T)) expected failures; over 400 members of 50 followers (20 000 draws
    of an indicator with p = 1 - e^(-0.5)) the mean is within 3.29 standard errors."""
    spec = dropout_spec(validate_config(_raw({"dropout": {"rate": 0.5, "seed": 9}}))
                        .communication, 50, 1e-3, 1.0)
    steps = spec.drop_steps(np.arange(400))
    p = 1 - math.exp(-0.5)
    frac = np.mean(steps[:, 1:] < NEVER)
    assert abs(frac - p) <= 3.29 * math.sqrt(p * (1 - p) / steps[:, 1:].size)


def test_dropout_with_the_implicit_scheme_is_refused_by_path():
    with pytest.raises(ConfigError) as exc:
        _problem(_raw({"dropout": [{"follower": 2, "t": 0.1}]}, scheme="implicit"))
    assert any(e.startswith("communication:") and "explicit" in e for e in exc.value.errors)


def test_the_final_errors_leave_out_the_followers_that_dropped_out():
    """Follower 2 of 4 drops out at t = 0 and drifts away (30 s, explicit at dt = 1e-4): the
    summary's ``final`` errors are those of the agents still flying, measured against their (kept
    or reassigned) slots, and name the dropped follower; the printed line says so; the formation
    settles without it."""
    from ti_encircle.cli.main import format_summary

    for reassign in (False, True):
        raw = _raw({"dropout": {"events": [{"follower": 2, "t": 0.0}], "reassign": reassign}},
                   t_final=30.0)
        raw["integration"].update(dt=1e-4, record_interval=100)  # explicit Euler's band < 1e-2
        res = simulate(validate_config(raw))
        fin = res.summary["final"]
        assert fin["dropped_followers"] == [2]
        assert fin["slot_angle_error_max_deg"] < 5.0, (reassign, fin)
        assert fin["distance_error_max"] < 0.05, (reassign, fin)  # the dropped one: metres off
        assert "follower 2 dropped out, not counted" in format_summary(res.summary)
        # the formation's errors leave it out from its dropout on, and the others settle
        assert np.isnan(res.formation["distance_error"][:, 2]).all()
        assert not np.isnan(np.delete(res.formation["distance_error"], 2, axis=1)).any()
        assert res.settling_time["formation"] is not None, (reassign, res.summary["unsettled"])
    plain = simulate(validate_config(_raw(None, t_final=0.2)))
    assert "dropped_followers" not in plain.summary["final"]
