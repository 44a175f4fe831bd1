"""The Taichi engine: launch strategies agree, failures are named, many runs in one process."""

from __future__ import annotations

import copy
import resource

import numpy as np
import pytest

from ti_encircle import load_config, simulate
from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.errors import SimulationError
from ti_encircle.problem.build import build_problem
from ti_encircle.config.scenarios import paper
from ti_encircle.topology import build_topology

PAPER = {**paper(), "integration": {"dt": 1e-4, "t_final": 0.2, "record_interval": 10}}


def scenario(**changes):
    """The paper scenario as a dict with dotted-key changes."""
    cfg = copy.deepcopy(PAPER)
    for key, value in changes.items():
        node = cfg
        parts = key.split("__")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    cfg["integration"].setdefault("scheme", "explicit")  # this module tests explicit Euler
    return cfg


def problem_of(cfg_dict):
    cfg = load_config(cfg_dict)
    return build_problem(cfg, build_topology(cfg))


@pytest.mark.parametrize("kind,m", [("ring", 4), ("watts_strogatz", 40), ("random_geometric", 60)])
def test_fused_and_per_step_launches_agree_bitwise(kind, m):
    cfg = scenario(followers={"count": m, "init": {"distribution": "uniform_box", "seed": 3}},
                   topology={"kind": kind, "pinned": {"evenly_spaced": 3},
                             "params": {"seed": 1} if kind != "ring" else {}},
                   observers={"init": {"error": 30.0, "seed": 4},
                              "target": {"alpha": 1.0, "beta": 1.0}, "leader": {"gamma": 1.0, "kappa": 1.0}},
                   integration={"dt": 1e-3, "t_final": 0.3, "record_interval": 7})
    pb = problem_of(cfg)
    a = Engine(launch="fused_loop").run(pb)
    b = Engine(launch="per_step").run(pb)
    assert a["stats"]["substeps_max"] > 1  # the 30 m observer errors need sub-steps
    for key in ("agents", "u", "s", "target", "target_obs_error", "leader_obs_error", "final_state"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert a["stats"] == b["stats"]


def test_per_step_ensemble_members_keep_their_own_settling_and_substeps():
    """One per-step launch advances every member with one h: the stiffest member's sub-steps are
    taken by all (so that member equals its fused-loop run), and each member's settling time is
    its own (they were all member 0's)."""
    cfg = scenario(integration__t_final=3.0, metrics__settle_tol=0.2,
                   ensemble={"size": 4, "seed": 3, "perturb": {"observer_error": [0.01, 30.0]}})
    runs = {}
    for launch in ("fused_loop", "per_step"):
        c = copy.deepcopy(cfg)
        c["integration"]["launch"] = launch
        runs[launch] = simulate(load_config(c))
    fused, per_step = runs["fused_loop"], runs["per_step"]
    settle = fused.member_settling("target_observer")
    assert len(set(settle)) > 1, settle  # the members settle at different times
    assert per_step.member_settling("target_observer") == settle
    stiff = [b for b in range(4) if np.array_equal(fused.agents[b], per_step.agents[b])]
    assert stiff, "the stiffest member takes its own sub-steps in both launches"


def test_record_interval_is_honoured_and_final_state_recorded():
    res = simulate(scenario(integration={"dt": 1e-3, "t_final": 0.105, "record_interval": 10}))
    # steps 0, 10, ..., 100 and the final step 105
    np.testing.assert_allclose(res.t, np.r_[np.arange(0, 101, 10), 105] * 1e-3)
    assert res.agents.shape == (12, 5, 6) and res.u.shape == (12, 5, 2)
    assert res.target_obs_error.shape == (12, 4)
    np.testing.assert_array_equal(res.agents[-1], res.final_state[:, :6])
    np.testing.assert_allclose(res.agents[0, 1:, :2], PAPER["followers"]["p0"])


def test_large_observer_errors_need_substeps_and_stay_finite():
    cfg = scenario(observers={"init": {"error": 300.0, "seed": 0}},
                   integration={"dt": 1e-3, "t_final": 0.5, "record_interval": 50})
    res = simulate(cfg)
    assert res.stats["substeps_max"] > 10
    assert np.isfinite(res.final_state).all()
    # without the rule (a huge limit) the same run is refused before it turns into NaN
    cfg["integration"]["substep_limit"] = 2.0
    cfg["integration"]["max_substeps"] = 2
    with pytest.raises(SimulationError, match=r"at t = 0 s \(step 0\).*sub-steps.*max_substeps = 2"):
        simulate(cfg)


def test_non_finite_state_names_time_agent_and_quantity():
    pb = problem_of(scenario(integration={"dt": 1e-3, "t_final": 1.0, "record_interval": 10}))
    pb.state0[0, 3, 14] = 1e306  # follower 3's leader-observer v_hat[x]: overflows at once
    pb.substep_limit = 1e300  # let the sig^2 term run away instead of sub-stepping
    for launch in ("fused_loop", "per_step"):
        with pytest.raises(SimulationError) as err:
            Engine(launch=launch).run(pb)
        msg = str(err.value)
        assert "non-finite state at t = 0 s (step 0" in msg, msg
        assert "follower" in msg and "leader-observer" in msg, msg


def test_kernels_compile_once_per_process():
    simulate(scenario())
    eng = Engine()
    for m in (4, 9, 30):
        cfg = scenario(followers={"count": m, "init": {"distribution": "uniform_disk", "seed": m}},
                       topology={"kind": "path", "pinned": [1]})
        eng.run(problem_of(cfg))
        assert eng.compile_s == 0.0


def test_six_hundred_scenarios_in_one_process():
    """Sweeps and the test suite run many scenarios: no crash, no leak, no recompilation."""
    kinds = ["ring", "path", "star", "complete", "grid", "watts_strogatz", "random_geometric", "barabasi_albert"]
    rss0 = None
    finals = []
    for n in range(600):
        m = 4 + n % 13
        kind = kinds[n % len(kinds)]
        params = {"seed": n} if kind in ("watts_strogatz", "random_geometric", "barabasi_albert") else {}
        if kind == "random_geometric":
            params["radius"] = 1.5  # above the unit square's diagonal: always connected
        if kind == "grid":
            m = 12
        cfg = scenario(followers={"count": m, "init": {"distribution": "uniform_box", "seed": n}},
                       topology={"kind": kind, "params": params, "pinned": {"first": 1 + n % 2}},
                       integration={"dt": 1e-3, "t_final": 0.05, "record_interval": 25},
                       controller={"sigma": 1.0 + (n % 5) * 0.1})
        res = simulate(cfg)
        assert res.wall_time["compile_s"] == 0.0 or n == 0
        assert np.isfinite(res.final_state).all()
        finals.append(float(res.final_state[1:, :2].sum()))
        if n == 50:
            rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    growth_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024
    assert growth_mb < 200, f"peak memory grew by {growth_mb:.0f} MB over 550 runs"
    assert len(set(finals)) > 100  # the runs really differ


@pytest.mark.parametrize("shared", [False, True])
def test_observer_init_error_per_follower_or_shared(shared):
    from ti_encircle.problem.build import PHI, PSI

    pb = problem_of(scenario(followers={"count": 30, "init": {"distribution": "uniform_box", "seed": 3}},
                             topology={"kind": "ring", "pinned": [1]},
                             observers={"init": {"error": 5.0, "seed": 7, "shared": shared}}))
    truth = np.concatenate([pb.target0[0], pb.state0[0, 0, 0:6]])  # target, then leader (p, v, a)
    offs = pb.state0[0, 1:, PHI:PSI + 6] - truth  # (M, 12)
    norms = np.hypot(offs[:, 0::2], offs[:, 1::2])  # (M, 6): per observer level
    assert norms.max() <= 5.0 and norms.max() > 1.0
    if shared:  # one draw: every follower starts at the same estimate
        assert np.all(offs == offs[0])
    else:
        assert len({tuple(np.round(o, 12)) for o in offs}) == 30
