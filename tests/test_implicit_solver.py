"""The implicit observer solve on hard graphs: one pinned follower on a ring (lambda_min ~ 1/M^2).

Newton-CG and the Gauss-Seidel sweeps stop at the same convergence test, so they must give the
same trajectories; Newton-CG must need far fewer sweeps; over-relaxation that cycles must be cut
back rather than left to run into the sweep cap.
"""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.topology import check_pinned, resolve_pinned


def hard_ring(m: int, t_final: float, **integration) -> dict:
    """A ring of m followers, follower 1 alone hears the leader, observers 10 m off the truth."""
    return {
        "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2]},
        "leader": {"p0": [-3.0, 2.0]},
        "followers": {"count": m, "init": {"distribution": "uniform_box",
                                           "box": [[-5, 5], [-5, 5]], "seed": 0}},
        "topology": {"kind": "ring", "pinned": [1]},
        "observers": {"target": {"alpha": 1.0, "beta": 1.0}, "leader": {"gamma": 1.0, "kappa": 20.0},
                      "init": {"error": 10.0, "seed": 1}},
        "integration": {"scheme": "implicit", "dt": 1e-2, "t_final": t_final, "record_interval": 5,
                        "implicit_max_sweeps": 20000, **integration},
    }


@pytest.fixture(scope="module")
def ring64():
    return {s: simulate(hard_ring(64, 3.0, implicit_solver=s)) for s in ("newton_cg", "gauss_seidel")}


def test_newton_cg_and_sweeps_reach_the_same_solution(ring64):
    nt, gs = ring64["newton_cg"], ring64["gauss_seidel"]
    for r in (nt, gs):
        assert r.stats["unconverged_steps"] == 0
    # the observers (errors of 10 m at t = 0) agree far below the settling tolerance
    assert np.max(np.abs(nt.target_obs_error - gs.target_obs_error)) < 1e-8
    assert np.max(np.abs(nt.leader_obs_error - gs.leader_obs_error)) < 1e-8
    assert np.max(np.abs(nt.agents - gs.agents)) < 1e-8


def test_newton_cg_needs_far_fewer_sweeps(ring64):
    nt, gs = ring64["newton_cg"].summary["implicit"], ring64["gauss_seidel"].summary["implicit"]
    assert nt["newton_steps_mean"] > 0 and gs["newton_steps_mean"] == 0
    assert nt["sweeps_mean"] * 10 < gs["sweeps_mean"]
    # and all of the Newton steps' CG iterations together cost fewer passes than the sweeps saved
    assert nt["sweeps_mean"] + nt["cg_iterations_mean"] < gs["sweeps_mean"]


def test_cycling_over_relaxation_is_cut_back():
    """At omega = 1.9 the sweeps cycle on this ring within the first second (measured: without
    the cut, steps ran into the cap with changes of order 1); the engine halves omega - 1."""
    r = simulate(hard_ring(64, 1.0, implicit_solver="gauss_seidel", implicit_omega=1.9))
    imp = r.summary["implicit"]
    assert imp["unconverged_steps"] == 0
    assert imp["omega_cuts"] >= 1 and imp["omega_final"] < 1.9


def test_newton_cg_agrees_with_the_numpy_reference():
    cfg = hard_ring(24, 1.0)
    ti = simulate(cfg)
    cfg["integration"]["backend"] = "numpy"
    ref = simulate(cfg)
    assert ti.stats["unconverged_steps"] == 0 and ref.stats["unconverged_steps"] == 0
    assert np.max(np.abs(ti.target_obs_error - ref.target_obs_error)) < 1e-7
    assert np.max(np.abs(ti.agents - ref.agents)) < 1e-7


def test_sqrt_pinning_rule():
    assert resolve_pinned({"evenly_spaced": "sqrt"}, n_followers=500).tolist() == \
        resolve_pinned({"evenly_spaced": 22}, n_followers=500).tolist()
    assert resolve_pinned({"first": "sqrt"}, n_followers=2).tolist() == [1]
    assert check_pinned({"highest_degree": "sqrt"}, 9) == []
    from ti_encircle import load_config
    from ti_encircle.errors import ConfigError

    cfg = hard_ring(9, 1.0)
    cfg["topology"]["pinned"] = {"evenly_spaced": "cube"}
    with pytest.raises(ConfigError, match=r"topology.pinned.evenly_spaced: expected a whole number "
                                          r">= 0 or sqrt"):
        load_config(cfg)


def test_shared_offset_settling_does_not_depend_on_the_ring_size():
    """experiments/scaling/shared: with one offset shared by all followers and one pinned
    follower, the target observer settles at the same step on rings of 32 and 64 (seed 1: 35.44
    s), although lambda_min(H) differs 3.6-fold; independent offsets do not (8.46 s and 8.79 s)."""
    times = {}
    for m in (32, 64):
        cfg = hard_ring(m, 40.0)
        cfg["observers"]["init"] = {"error": 10.0, "seed": 1, "shared": True}
        r = simulate(cfg)
        assert r.stats["unconverged_steps"] == 0
        times[m] = r.settling_time["target_observer"]
    assert times[32] == times[64] == pytest.approx(35.44, abs=0.011)


def test_auto_over_relaxation_is_estimated_for_the_implicit_scheme_only(monkeypatch):
    """``implicit_omega: auto`` needs lambda_min(H), an eigen-solve of minutes at 10^5-10^6
    followers: an explicit run never reads it, so it must not pay for it."""
    from ti_encircle.problem import build as problem_mod
    from ti_encircle.config import load_config
    from ti_encircle.topology import build_topology

    calls = []
    real = problem_mod.sor_omega
    monkeypatch.setattr(problem_mod, "sor_omega", lambda topo: calls.append(1) or real(topo))
    for scheme, expected in (("explicit", 0), ("implicit", 1)):
        cfg = load_config(hard_ring(16, 0.1, scheme=scheme))
        pb = problem_mod.build_problem(cfg, build_topology(cfg))
        assert len(calls) == expected and pb.scheme == scheme
    assert pb.implicit_omega == real(build_topology(cfg)) > 1.0
