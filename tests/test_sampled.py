"""The sampled scheme (issue 27, docs/sampled.md): per-agent implicit steps on held messages.

* where the global solve decouples (one follower, pinned) the sampled scheme with T_s = dt is
  the implicit scheme (its local solve is the implicit one's, exact);
* on the paper's ring the steady observer error grows with T_s, within the derived band
  ``T_s |v_T| d_max / lambda_min(H)``;
* Taichi equals the NumPy reference with noise, loss (Bernoulli and Gilbert-Elliott), delay,
  dropout, a schedule of switching graphs and the threshold trigger on the same streams, and an
  ensemble member equals its single run;
* the new keys are checked with their YAML paths (switching by proximity runs too:
  tests/test_sampled_proximity.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError

PAPER = "configs/paper.yaml"
SHORT = ["integration.t_final=0.3", "integration.dt=0.001", "output.observer_components=false",
         "integration.scheme=sampled"]
KEYS = ("agents", "u", "target", "target_obs_error", "leader_obs_error")
SCHEDULE = ("communication={switching: {kind: schedule, dwell: 0.05, graphs: [{kind: ring}, "
            "{kind: path}, {kind: complete}]}, loss: {model: gilbert_elliott, p_gb: 0.1, "
            "p_bg: 0.3, seed: 2}, period: 0.003, delay: 0.002, noise: {std: 0.001}, "
            "dropout: [{follower: 3, t: 0.12}]}")
IMPERFECT = [
    "communication={period: 0.01, trigger: {kind: threshold, constant: 0.01, decaying: 0.2, "
    "rate: 3.0}, noise: {std: 0.001, seed: 3}, delay: 0.002, loss: {model: bernoulli, p: 0.2, "
    "seed: 4}, dropout: [{follower: 2, t: 0.1}]}",
    "communication={period: 0.003, delay: 0.005, loss: {model: gilbert_elliott, p_gb: 0.1, "
    "p_bg: 0.3, seed: 2}, dropout: {rate: 2.0, seed: 1}}",
]


def _arrays(res):
    return {k: np.asarray(getattr(res, k)) for k in KEYS}


def test_one_pinned_follower_sampled_with_ts_dt_is_the_implicit_scheme():
    one = ["followers.count=1", "followers.p0=[[4.0, 1.0]]", "topology={kind: ring, pinned: [1]}",
           "integration.backend=numpy", "integration.t_final=1"]
    a = simulate(load_config(PAPER, SHORT + one))
    b = simulate(load_config(PAPER, SHORT + one + ["integration.scheme=implicit"]))
    for k, v in _arrays(a).items():
        np.testing.assert_allclose(v, _arrays(b)[k], rtol=0, atol=1e-12, err_msg=k)
    assert a.stats["messages_sent"] == 2 * 1000  # leader and follower, every step


@pytest.mark.slow
def test_one_pinned_follower_sampled_is_the_implicit_scheme_on_taichi_too():
    """The same on the engine (the implicit kernel's fresh compile: slow tier)."""
    one = ["followers.count=1", "followers.p0=[[4.0, 1.0]]", "topology={kind: ring, pinned: [1]}",
           "integration.t_final=1"]
    a = simulate(load_config(PAPER, SHORT + one))
    b = simulate(load_config(PAPER, SHORT + one + ["integration.scheme=implicit"]))
    for k, v in _arrays(a).items():
        np.testing.assert_allclose(v, _arrays(b)[k], rtol=0, atol=1e-12, err_msg=k)


def test_the_steady_error_grows_with_the_period_within_the_derived_band():
    errs = []
    for steps in (1, 5, 20):
        res = simulate(load_config(PAPER, SHORT + ["integration.t_final=6",
                                                   f"communication={{period: {steps * 1e-3}}}"]))
        late = np.asarray(res.t) >= 4.0
        errs.append(float(np.asarray(res.target_obs_error)[late].max()))
        assert res.summary["exchange"]["messages_per_agent_per_second"] == pytest.approx(
            1.0 / (steps * 1e-3), rel=1e-3)
        lam = res.summary["lambda_min_H"]
        band = steps * 1e-3 * np.hypot(0.5, 0.2) * 3.0 / lam  # T_s |v_T| d_max / lambda_min(H)
        assert 0.5 * band < errs[-1] <= band, (steps, errs[-1], band)
        # the derivation's prediction T_s |v_T| max_i (H^-1 D 1)_i (docs/sampled.md): 0.0070,
        # 0.035 and 0.140 m here, measured 0.0065, 0.034 and 0.139
        from scipy.sparse.linalg import spsolve

        topo = res.topology
        gain = np.max(spsolve(topo.H.tocsc(), np.diff(topo.indptr) + np.asarray(topo.a0)))
        predicted = steps * 1e-3 * np.hypot(0.5, 0.2) * gain
        assert errs[-1] == pytest.approx(predicted, rel=0.1), (steps, errs[-1], predicted)
    assert errs[0] < errs[1] < errs[2]


@pytest.mark.parametrize("case", range(len(IMPERFECT)))
def test_taichi_equals_numpy_on_imperfect_messages(case):
    cfg = SHORT + [IMPERFECT[case]]
    ti_res = simulate(load_config(PAPER, cfg))
    np_res = simulate(load_config(PAPER, cfg + ["integration.backend=numpy"]))
    for k, a in _arrays(ti_res).items():
        np.testing.assert_allclose(a, _arrays(np_res)[k], rtol=0, atol=1e-9, err_msg=k)
    for k in ("messages_sent", "links_delivered", "links_sent"):
        assert ti_res.stats[k] == np_res.stats[k], k
    assert 0 < ti_res.stats["links_delivered"] < ti_res.stats["links_sent"]
    assert ti_res.summary["exchange"]["messages"] == ti_res.stats["messages_sent"]


def test_switching_graphs_taichi_equals_numpy_and_a_constant_schedule_is_the_fixed_graph():
    """A schedule of ring, path and complete graphs with every imperfection: both backends alike,
    the same graph record; a schedule that repeats the topology's graph changes nothing."""
    ti_res = simulate(load_config(PAPER, SHORT + [SCHEDULE]))
    np_res = simulate(load_config(PAPER, SHORT + [SCHEDULE, "integration.backend=numpy"]))
    for k, a in _arrays(ti_res).items():
        np.testing.assert_allclose(a, _arrays(np_res)[k], rtol=0, atol=1e-9, err_msg=k)
    for k in ("messages_sent", "links_delivered", "links_sent"):
        assert ti_res.stats[k] == np_res.stats[k], k
    sw = ti_res.summary["communication"]["switching"]
    assert sw == np_res.summary["communication"]["switching"]
    assert sw["graph_changes"] == 6
    same = simulate(load_config(PAPER, SHORT + [
        "communication={switching: {kind: schedule, dwell: 0.05, graphs: [{kind: ring}]}}"]))
    fixed = _arrays(simulate(load_config(PAPER, SHORT)))
    for k, a in _arrays(same).items():
        np.testing.assert_array_equal(a, fixed[k], err_msg=k)


def test_reassigned_slots_taichi_equals_numpy():
    """Dropout with ``reassign``: the remaining followers take the new slots from the dropout's
    step on, alike in both backends (and not the run that keeps the slots)."""
    ra = ("communication={period: 0.002, noise: {std: 0.001}, dropout: {events: [{follower: 2, "
          "t: 0.1}, {follower: 4, t: 0.2}], reassign: true}}")
    ti_res = simulate(load_config(PAPER, SHORT + [ra]))
    np_res = simulate(load_config(PAPER, SHORT + [ra, "integration.backend=numpy"]))
    for k, a in _arrays(ti_res).items():
        np.testing.assert_allclose(a, _arrays(np_res)[k], rtol=0, atol=1e-9, err_msg=k)
    kept = simulate(load_config(PAPER, SHORT + [ra.replace("reassign: true", "reassign: false")]))
    assert np.max(np.abs(np.asarray(kept.agents) - np.asarray(ti_res.agents))) > 1e-3
    assert ti_res.summary["communication"]["dropout"]["slots"] == "reassigned evenly"


def test_the_trigger_sends_fewer_messages_than_periodic_exchange():
    periodic = simulate(load_config(PAPER, SHORT + ["communication={period: 0.002}"]))
    trig = simulate(load_config(PAPER, SHORT + [
        "communication={period: 0.002, trigger: {kind: threshold, constant: 0.05}}"]))
    assert periodic.stats["messages_sent"] == 5 * 150
    assert 5 <= trig.stats["messages_sent"] < periodic.stats["messages_sent"]


def test_an_ensemble_member_equals_its_single_run():
    cfg = SHORT + [IMPERFECT[0]]
    single = simulate(load_config(PAPER, cfg))
    ens = simulate(load_config(PAPER, cfg + ["ensemble={size: 2, seed: 1}"]))
    for k in ("agents", "u"):
        np.testing.assert_array_equal(np.asarray(getattr(ens, k))[0], _arrays(single)[k])
    assert int(ens.stats["messages_sent"][0]) == single.stats["messages_sent"]
    rate = ens.summary["exchange"]["messages_per_agent_per_second"]
    assert rate["min"] <= single.summary["exchange"]["messages_per_agent_per_second"] <= rate["max"]


@pytest.mark.parametrize("extra,expect", [
    (["communication={period: 0.0025}"], "communication.period: period 0.0025 s is 2.5 steps"),
    (["integration.scheme=explicit", "communication={period: 0.002}"],
     "communication.period: sets the message exchange of integration.scheme: sampled"),
    (["integration.scheme=implicit", "communication={trigger: {kind: threshold}}"],
     "communication.trigger: sets the message exchange"),
])
def test_the_new_keys_are_checked_with_their_paths(extra, expect):
    with pytest.raises(ConfigError) as err:
        simulate(load_config(PAPER, SHORT + extra))
    assert expect in str(err.value)


@pytest.mark.slow
@pytest.mark.parametrize("launch", ["fused_loop", "per_step"])
@pytest.mark.parametrize("feature", ["disturbance", "leader_feedforward", "observer_components",
                                     "proximity", "rotation", "target_input"])
def test_every_feature_that_says_sampled_runs_it_taichi_equal_to_numpy(feature, launch):
    """The conformance matrix's sampled cells (a fresh kernel instance each: slow tier)."""
    from test_conformance import CASES

    cfg = SHORT + CASES[feature][0] + [f"integration.launch={launch}"]
    a = simulate(load_config(PAPER, cfg))
    b = simulate(load_config(PAPER, cfg + ["integration.backend=numpy"]))
    for k, v in _arrays(a).items():
        np.testing.assert_allclose(v, _arrays(b)[k], rtol=0, atol=1e-9, err_msg=k)


@pytest.mark.slow
def test_the_per_step_launch_equals_the_fused_one():
    """Three parallel launches a step (ensembles too) give the fused kernel's run, counts
    included (a fresh compile of the per-step kernels, about 10 s: slow tier)."""
    cfg = SHORT + [SCHEDULE, "ensemble={size: 2, seed: 1}"]
    a = simulate(load_config(PAPER, cfg + ["integration.launch=per_step"]))
    b = simulate(load_config(PAPER, cfg + ["integration.launch=fused_loop"]))
    for k, v in _arrays(a).items():
        np.testing.assert_array_equal(v, _arrays(b)[k], err_msg=k)
    for k in ("messages_sent", "links_delivered", "links_sent", "last_exceed_target"):
        np.testing.assert_array_equal(a.stats[k], b.stats[k], err_msg=k)
