"""Switching graphs (issue 13, docs/communication.md "Switching graphs"): schedule and proximity
switching in whole runs, the graph record, and the refusals.

The paper's scenario (4 followers on a ring pinned at follower 1, explicit scheme), shortened.
The Taichi side rebuilds one union CSR with per-member masks; the reference rewires its own link
list per member (dense distances for the proximity pairs): they share no step code, so their
agreement checks both.
"""

import json
from dataclasses import replace

import numpy as np
import pytest
import yaml

from test_comm_run import ARRAYS, _problem, _raw, _same, _taichi
from ti_encircle.backends.numpy.driver import run_reference_raw
from ti_encircle.features.communication.spec import CommSpec
from ti_encircle.config import validate_config
from ti_encircle.errors import ConfigError

#: Taichi against the reference on runs through the communication path: the tolerance of the
#: dropout runs (tests/test_comm_dropout.py), rounding accumulated over the run.
XVAL = 1e-9
RING_PATH_SPLIT = {"kind": "schedule", "dwell": 0.05,
                   "graphs": [{"kind": "ring"}, {"kind": "path"},
                              {"kind": "edges", "edges": [[1, 2], [3, 4]]}]}


def _diff(a, b):
    return max(float(np.max(np.abs(getattr(a, k) - getattr(b, k)))) for k in ARRAYS)


def _log(run, b=0):
    return json.loads(str(run.switching[b]))


def test_a_schedule_of_one_graph_is_the_fixed_graph_bit_for_bit():
    """Taichi: bit for bit in both launches. The reference: its communication path (forced on
    with zero imperfections) bit for bit, the perfect path to rounding."""
    base = _problem(_raw(t_final=0.3))
    one = _problem(_raw({"switching": {"kind": "schedule", "graphs": [{"kind": "ring"}],
                                       "dwell": 0.05}}, t_final=0.3))
    for launch in ("fused_loop", "per_step"):
        run = _taichi(one, launch)
        assert _same(_taichi(base, launch), run)
        assert _log(run)["changes"] == 0 and _log(run)["steps_held"] == 300
    forced = replace(base, comm=CommSpec(noise_std=np.zeros(3)))
    ref = run_reference_raw(one)
    assert _same(run_reference_raw(forced), ref)
    assert _diff(run_reference_raw(base), ref) <= 1e-13


def test_proximity_past_every_distance_is_the_fixed_complete_graph():
    raw = _raw({"switching": {"kind": "proximity", "radius": 1e3, "every": 7}}, t_final=0.3)
    raw["topology"] = {"kind": "complete", "pinned": [1]}
    fixed = _raw(None, t_final=0.3)
    fixed["topology"] = {"kind": "complete", "pinned": [1]}
    pb, pf = _problem(raw), _problem(fixed)
    assert _same(_taichi(pb), _taichi(pf))
    forced = replace(pf, comm=CommSpec(noise_std=np.zeros(3)))
    assert _same(run_reference_raw(forced), run_reference_raw(pb))


@pytest.fixture(scope="module")
def schedule_runs():
    pb = _problem(_raw({"switching": RING_PATH_SPLIT, "noise": {"std": 0.01, "seed": 3},
                        "loss": {"model": "gilbert_elliott", "p_gb": 0.1, "p_bg": 0.3}},
                       t_final=0.4))
    return {"fused_loop": _taichi(pb, "fused_loop"), "per_step": _taichi(pb, "per_step"),
            "numpy": run_reference_raw(pb)}


def test_taichi_equals_numpy_on_a_noisy_lossy_schedule_run(schedule_runs):
    r = schedule_runs
    assert _same(r["fused_loop"], r["per_step"])
    assert _diff(r["fused_loop"], r["numpy"]) <= XVAL
    assert np.array_equal(r["fused_loop"].links[0], r["numpy"].links[0])  # the same packets


def test_a_schedule_that_splits_the_graph_is_recorded_with_times(schedule_runs):
    """Graph 2 ({1-2, 3-4}) leaves 3 and 4 without a path to the leader from 0.1 s to 0.15 s,
    and again from 0.25 s: the events, the samples and the fraction held say so, alike in both
    backends."""
    log = _log(schedule_runs["fused_loop"])
    assert log == _log(schedule_runs["numpy"])
    ev = [(e["t"], e["connected"], e["cut_off"]) for e in log["events"]]
    assert ev[:4] == [(0.0, True, []), (0.1, False, [3, 4]), (0.15, True, []),
                      (0.25, False, [3, 4])]
    assert log["events"][1]["lambda_min_h"] == 0.0 and log["events"][0]["lambda_min_h"] > 0
    assert log["steps_held"] == 400 - 2 * 50  # steps 100-149 and 250-299 broken
    conn = np.array(log["samples"]["connected"])  # a sample every 10 steps, t = 0 .. 0.4
    assert conn[10:15].tolist() == [0] * 5 and conn[15] == 1


def test_switching_combined_with_delay_and_dropout_agrees_across_backends():
    """A link that (re)appears starts as at t = 0 (held = the value it carries then, a fresh
    Gilbert-Elliott state): defined alike on both sides, delay ring and dropout included."""
    pb = _problem(_raw({"switching": RING_PATH_SPLIT, "delay": 0.003,
                        "loss": {"model": "bernoulli", "p": 0.3, "seed": 2},
                        "dropout": [{"follower": 2, "t": 0.22}]}, t_final=0.35))
    a, n = _taichi(pb), run_reference_raw(pb)
    assert _diff(a, n) <= XVAL and _log(a) == _log(n)
    assert any(e["t"] == 0.22 for e in _log(a)["events"])  # the dropout is in the record


@pytest.fixture(scope="module")
def proximity_problem():
    """R_c = 3 m: the followers start 5-7 m apart (3 of 4 cut off) and end on the 2 m ring."""
    return _problem(_raw({"switching": {"kind": "proximity", "radius": 3.0, "every": 10}},
                         t_final=3.0))


def test_a_proximity_run_that_joins_up_is_reported_with_the_times(proximity_problem):
    from ti_encircle.cli.main import format_summary
    from ti_encircle.simulation import simulate

    runs = {launch: _taichi(proximity_problem, launch) for launch in ("fused_loop", "per_step")}
    ref = run_reference_raw(proximity_problem)
    assert _same(runs["fused_loop"], runs["per_step"])
    assert _diff(runs["fused_loop"], ref) <= XVAL
    log = _log(runs["fused_loop"])
    assert log == _log(ref)
    ev = [(e["t"], e["connected"], e["cut_off"]) for e in log["events"]]
    assert ev[0] == (0.0, False, [2, 3, 4]) and ev[-1][1:] == (True, [])
    t_join = ev[-1][0]
    assert 1.0 < t_join < 3.0 and log["steps_held"] == 3000 - round(t_join * 1000)
    raw = _raw({"switching": {"kind": "proximity", "radius": 3.0, "every": 10}}, t_final=3.0)
    summary = simulate(validate_config(raw)).summary
    c = summary["communication"]
    assert c["assumption_2_1_held"] is False and c["switching"]["events"] == log["events"]
    text = format_summary(summary)
    assert "switching: proximity R_c = 3 m every 10 steps" in text
    assert f"t = {t_join:g} s: graph connected and pinned" in text
    assert "cut off from the leader: 2, 3, 4" in text


def test_an_ensemble_member_is_its_single_run_and_the_reference(proximity_problem):
    """Followers offset per member: each member its own proximity graph in one union CSR,
    equal to its single run bit for bit and to the reference at the cross-validation tolerance;
    the summary aggregates the members."""
    from ti_encircle.problem.batch import batch_problem
    from ti_encircle.results.ensemble import format_ensemble_summary
    from ti_encircle.simulation import simulate

    raw = _raw({"switching": {"kind": "proximity", "radius": 3.0, "every": 10},
                "noise": {"std": 0.01, "seed": 1}}, t_final=1.5)
    raw["ensemble"] = {"size": 3, "seed": 2, "perturb": {"follower_offset": 2.0}}
    cfg = validate_config(raw)
    pb = _problem(raw)
    ens = _taichi(batch_problem(pb, cfg.ensemble))
    assert len({json.dumps(_log(ens, b)["events"]) for b in range(3)}) > 1  # graphs differ
    for b in range(3):
        one = batch_problem(pb, cfg.ensemble, members=range(b, b + 1))
        single = _taichi(one)
        assert np.array_equal(single.final_state[0], ens.final_state[b])
        assert _log(single) == _log(ens, b)
        ref = run_reference_raw(one)
        assert np.max(np.abs(ref.final_state[0] - ens.final_state[b])) <= XVAL
        assert _log(ref) == _log(ens, b)
    summary = simulate(cfg).summary
    sw = summary["communication"]["switching"]
    held = sum(m["assumption_2_1_held"] for m in sw["per_member"])
    assert sw["members"] == 3 and sw["members_assumption_2_1_held"] == held
    assert summary["communication"]["assumption_2_1_held"] == held / 3
    assert len(sw["samples"]["fraction_held"]) == len(ens.t)
    assert f"held throughout in {held} of 3 members" in format_ensemble_summary(summary)


@pytest.mark.parametrize("section, path, words", [
    ({"kind": "proximity", "radius": 2.0, "every": 0}, "communication.switching.every",
     "must be"),
    ({"kind": "schedule", "graphs": [{"kind": "ring"}], "dwell": 0.0015},
     "communication.switching.dwell", "whole number of steps"),
    ({"kind": "schedule", "graphs": [{"kind": "edges", "edges": [[1, 9]]}], "dwell": 0.01},
     "communication.switching.graphs[0].edges", "names a follower outside 1..4"),
    ({"kind": "schedule", "graphs": [{"kind": "ring", "pinned": [2]}], "dwell": 0.01},
     "communication.switching.graphs[0].pinned", "kept fixed"),
])
def test_bad_switching_input_names_its_yaml_path(section, path, words):
    with pytest.raises(ConfigError) as exc:
        validate_config(_raw({"switching": section}))
    assert any(e.startswith(path + ":") and words in e for e in exc.value.errors), exc.value.errors


def test_switching_with_the_implicit_scheme_is_refused(tmp_path, capsys):
    from ti_encircle.cli.main import main

    sw = {"switching": {"kind": "proximity", "radius": 2.0, "every": 5}}
    with pytest.raises(ConfigError) as exc:
        validate_config(_raw(sw, scheme="implicit"))
    assert any(e.startswith("communication.switching:") and "explicit scheme only" in e
               for e in exc.value.errors)
    # auto never resolves to a scheme a section refuses (issue 27): not implicit here
    pb = _problem(_raw(sw, scheme="auto"))
    assert pb.scheme != "implicit"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_raw({"switching": {"kind": "proximity", "radius": 2.0,
                                                       "every": -3}})))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "communication.switching.every" in err and "Traceback" not in err
