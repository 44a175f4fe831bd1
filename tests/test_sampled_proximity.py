"""Switching by proximity under the sampled scheme (issue 27 item 1, docs/sampled.md "Switching
by proximity"): the follower graph rebuilt from the positions every ``every`` steps, links that
appear holding nothing until a message is delivered over them, links that vanish forgotten.

The paper's scenario with the followers thrown apart (``followers.v0``) so that within 0.6 s the
pair 2-4 leaves the radius and the pair 1-3 enters it: the graph really changes (edge counts
over the recorded positions, the graph record's changes). The engine (one union CSR for the
ensemble, per-member link states) and the NumPy reference (one member's own link list, dense
distances) share no step code; their agreement checks both.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.features.communication.links import proximity_edges

PAPER = "configs/paper.yaml"
RADIUS = 4.0
BASE = ["integration.t_final=0.6", "integration.dt=0.001", "output.observer_components=false",
        "integration.scheme=sampled", "integration.record_interval=10",
        "followers.v0=[[0, 4], [4, 0], [0, -4], [-4, 0]]"]
SW = f"switching: {{kind: proximity, radius: {RADIUS}, every: 5}}"
#: Perfect messages every step; noise, Bernoulli loss and the trigger on a period of 10 steps
#: (links appearing between exchanges wait); Gilbert-Elliott loss, a delay longer than the
#: period and a dropout.
CASES = {
    "perfect": f"communication={{{SW}}}",
    "noise_loss_trigger": f"communication={{{SW}, period: 0.01, trigger: {{kind: threshold, "
                          "constant: 0.01, decaying: 0.2, rate: 3.0}, noise: {std: 0.001, "
                          "seed: 3}, loss: {model: bernoulli, p: 0.2, seed: 4}}",
    "ge_delay_dropout": f"communication={{{SW}, period: 0.003, delay: 0.005, loss: {{model: "
                        "gilbert_elliott, p_gb: 0.1, p_bg: 0.3, seed: 2}, dropout: "
                        "[{follower: 3, t: 0.3}]}",
}
KEYS = ("agents", "u", "target", "target_obs_error", "leader_obs_error")
COUNTS = ("messages_sent", "links_delivered", "links_sent")


def _close(a, b, atol=1e-9):
    for k in KEYS:
        np.testing.assert_allclose(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)), rtol=0,
                                   atol=atol, err_msg=k)


@pytest.mark.parametrize("case", list(CASES))
def test_taichi_equals_numpy_and_the_graph_changes(case):
    cfg = BASE + [CASES[case]]
    ti_res = simulate(load_config(PAPER, cfg))
    np_res = simulate(load_config(PAPER, cfg + ["integration.backend=numpy"]))
    _close(ti_res, np_res)
    for k in COUNTS:
        assert ti_res.stats[k] == np_res.stats[k], k
    sw = ti_res.summary["communication"]["switching"]
    assert sw == np_res.summary["communication"]["switching"]  # the same graph record
    assert sw["kind"] == "proximity" and sw["graph_changes"] == 2
    # the graph really changes: the edges of the recorded positions go 1 -> 0 -> 1
    pos = np.asarray(ti_res.agents)[:, 1:, 0:2]
    counts = [len(proximity_edges(p, RADIUS)) for p in pos]
    assert counts[0] == 1 and min(counts) == 0 and counts[-1] == 1
    drop = int(np.argmin(counts))
    assert {tuple(e) for e in proximity_edges(pos[0], RADIUS)} == {(2, 4)}
    assert {tuple(e) for e in proximity_edges(pos[-1], RADIUS)} == {(1, 3)}
    assert ti_res.t[drop] < ti_res.t[-1]
    assert ti_res.summary["scheme"] == "sampled"


def test_a_new_link_holds_nothing_until_a_message_arrives():
    """Followers 1 and 3 close in, 2 and 4 stay linked; messages every 50 steps. Checked every
    5 steps, the link 1-3 enters the graph at t = 0.11 s but holds nothing until the exchange at
    0.15 s: the run equals the one that checks the graph at the exchanges only (every 50 steps:
    the link appears at 0.15 s) bit for bit, and differs, from 0.15 s on, from the one that
    checks every 200 steps (the link appears at 0.2 s): once it holds a message it is used."""
    base = ["integration.t_final=0.3", "integration.dt=0.001", "integration.scheme=sampled",
            "output.observer_components=false", "integration.record_interval=10",
            "integration.backend=numpy", "followers.v0=[[0, 4], [0, 0], [0, -4], [0, 0]]"]
    runs = {}
    for every in (5, 50, 200):
        runs[every] = simulate(load_config(PAPER, base + [
            f"communication={{switching: {{kind: proximity, radius: {RADIUS}, every: {every}}}, "
            "period: 0.05}"]))
    joins = {e: [(ev["t"], ev["cut_off"]) for ev in r.summary["communication"]["switching"]
                 ["events"]] for e, r in runs.items()}
    assert joins[5] == [(0.0, [2, 3, 4]), (0.11, [2, 4])]  # 2-4 linked throughout, 1 pinned
    assert joins[50] == [(0.0, [2, 3, 4]), (0.15, [2, 4])]
    assert joins[200] == [(0.0, [2, 3, 4]), (0.2, [2, 4])]
    for k in KEYS:
        np.testing.assert_array_equal(np.asarray(getattr(runs[5], k)),
                                      np.asarray(getattr(runs[50], k)), err_msg=k)
    t = np.asarray(runs[5].t)
    gap = np.abs(np.asarray(runs[5].agents) - np.asarray(runs[200].agents)).max(axis=(1, 2))
    assert gap[t <= 0.15].max() == 0.0 and gap[t >= 0.2].min() > 0.0


def test_an_ensemble_member_equals_its_single_run_and_the_reference():
    """Followers offset per member: each member its own proximity graph in one union CSR, equal
    to its single run bit for bit and to the reference at the cross-validation tolerance."""
    from ti_encircle.backends.numpy.driver import run_reference_raw
    from ti_encircle.backends.taichi.engine import Engine
    from ti_encircle.problem.batch import batch_problem
    from ti_encircle.problem.build import build_problem
    from ti_encircle.topology import build_topology

    cfg = load_config(PAPER, BASE + [CASES["noise_loss_trigger"], "integration.t_final=0.3",
                                     "ensemble={size: 2, seed: 2, perturb: {follower_offset: "
                                     "1.0}}"])
    pb = build_problem(cfg, build_topology(cfg), scheme="sampled")
    engine = Engine()
    ens = engine.run_raw(batch_problem(pb, cfg.ensemble))
    logs = [json.loads(str(ens.switching[b])) for b in range(2)]
    assert len({json.dumps(g["events"]) for g in logs}) > 1  # the members' graphs differ
    for b in range(2):
        one = batch_problem(pb, cfg.ensemble, members=range(b, b + 1))
        single = engine.run_raw(one)
        for k in ("agents", "u", "final_state"):
            assert np.array_equal(getattr(single, k)[0], getattr(ens, k)[b]), (b, k)
        assert json.loads(str(single.switching[0])) == logs[b]
        ref = run_reference_raw(one)
        assert np.max(np.abs(ref.final_state[0] - ens.final_state[b])) <= 1e-9
        assert json.loads(str(ref.switching[0])) == logs[b]


@pytest.mark.slow
def test_the_per_step_launch_equals_the_fused_one():
    """Three parallel launches a step give the fused kernel's run, counts included (a fresh
    compile of the per-step kernels: slow tier)."""
    cfg = BASE + [CASES["ge_delay_dropout"], "ensemble={size: 2, seed: 1, perturb: "
                  "{follower_offset: 1.0}}"]
    a = simulate(load_config(PAPER, cfg + ["integration.launch=per_step"]))
    b = simulate(load_config(PAPER, cfg + ["integration.launch=fused_loop"]))
    for k in KEYS:
        np.testing.assert_array_equal(np.asarray(getattr(a, k)), np.asarray(getattr(b, k)),
                                      err_msg=k)
    for k in COUNTS:
        np.testing.assert_array_equal(a.stats[k], b.stats[k], err_msg=k)
