"""The barrier-function safety filter (``safety: {method: cbf, ...}``, docs/collisions.md).

* the per-agent programme: the NumPy reference's KKT solver against SciPy's SLSQP;
* the configuration: its errors and the leader observer's gain margin from ``validate``;
* Taichi equals the NumPy reference on a crowded cbf run over its first 0.4 s (both launches, and
  with the leader's priority), and (slow) over 2.5 s, through its relaxed steps;
* a head-on pair and a crowded start that collide without the filter keep every pair farther
  apart than two vehicle radii with it.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.config.scenarios import crowded_start, paper
from ti_encircle.errors import ConfigError
from ti_encircle.features.proximity.numpy_cbf import box_rows, least_relaxation, solve_kkt

PAPER = "configs/paper.yaml"
#: the filter of the tests: d_s 0.25 m (vehicle.radius 0.1), the box 5 m/s^2
CBF = {"method": "cbf", "radius": 0.25, "max_accel": 5.0, "sensing_radius": 1.0}


def _pairwise_min(res, target: bool = True) -> float:
    """The smallest distance between two agents (or an agent and the target) over the records."""
    p = res.agents[:, :, 0:2]
    if target:
        p = np.concatenate([p, res.target[:, None, 0:2]], axis=1)
    d = np.hypot(p[:, :, None, 0] - p[:, None, :, 0], p[:, :, None, 1] - p[:, None, :, 1])
    n = p.shape[1]
    d[:, np.arange(n), np.arange(n)] = np.inf
    return float(d.min())


@pytest.mark.parametrize("seed", range(20))
def test_the_kkt_solver_equals_slsqp(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 7))
    ang = rng.uniform(0, 2 * np.pi, k)
    a = np.column_stack([np.cos(ang), np.sin(ang)])
    c = rng.uniform(-2.0, 1.0, k)
    ba, bc = box_rows(3.0)
    aa, cc = np.vstack([a, ba]), np.concatenate([c, bc])
    u0 = rng.uniform(-4.0, 4.0, 2)
    got = solve_kkt(aa, cc, u0)
    if got is None:  # infeasible: the least relaxation makes it feasible, and no less does
        delta = least_relaxation(a, c, 3.0)
        assert delta > 0
        assert solve_kkt(aa, np.concatenate([c - delta * (1 + 1e-9) - 1e-12, bc]), u0) is not None
        assert solve_kkt(aa, np.concatenate([c - 0.99 * delta, bc]), u0) is None
        return
    ref = minimize(lambda u: np.sum((u - u0) ** 2), np.zeros(2), jac=lambda u: 2 * (u - u0),
                   constraints=[{"type": "ineq", "fun": lambda u: aa @ u - cc,
                                 "jac": lambda u: aa}], method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 200})
    assert np.all(aa @ got >= cc - 1e-9)
    np.testing.assert_allclose(got, ref.x, atol=1e-6)


def test_the_sections_errors_name_the_key():
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, ["safety={method: cbf, radius: 0.3}"])
    assert "safety.max_accel: required key is missing" in str(err.value)
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, ["safety={method: cbf, radius: 0.3, max_accel: 2, gain: 1}"])
    assert "safety.gain: unknown key (valid keys: method, radius, max_accel" in str(err.value)
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, ["safety={method: cbf, radius: 0.3, max_accel: 2, "
                            "sensing_radius: 0.2}"])
    assert "safety.sensing_radius: 0.2 m is not above safety.radius" in str(err.value)
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, ["safety={method: barrier, radius: 0.3}"])
    assert "safety.method is potential or cbf" in str(err.value)
    # method absent and method: potential are the push, as before
    a = load_config(PAPER, ["safety={radius: 0.3, gain: 2}"])
    b = load_config(PAPER, ["safety={method: potential, radius: 0.3, gain: 2}"])
    assert a.safety.cap == b.safety.cap == 2.0 and "method" not in a.to_dict()["safety"]


def test_validate_checks_the_leader_observers_gain_margin(capsys):
    from ti_encircle.cli.main import main

    base = ["--set", "integration.scheme=explicit", "--set",
            "safety={method: cbf, radius: 0.3, max_accel: 2.0}"]
    assert main(["validate", PAPER] + base) == 0  # kappa "paper": 0.5 i, far below r a_max
    assert "observers.leader.kappa: the a level's smallest gain 0.5 does not exceed r x " \
           "safety.max_accel" in capsys.readouterr().out
    assert main(["validate", PAPER] + base + ["--set", "observers.leader.kappa=20"]) == 0
    assert "observers.leader.kappa" not in capsys.readouterr().out


def _crowd(t_final, cbf=True, backend="taichi", launch="auto", count=12, record=10):
    section = dict(cbf) if isinstance(cbf, dict) else (dict(CBF) if cbf else None)
    raw = crowded_start(count, 0.4, t_final, "explicit", section)
    raw["integration"].update(backend=backend, launch=launch, record_interval=record)
    return load_config(raw)


@pytest.fixture(scope="module")
def crowd_reference():
    """The NumPy reference's and the unfiltered Taichi run's first 0.4 s of a crowd of 8."""
    return (simulate(_crowd(0.4, backend="numpy", count=8)),
            simulate(_crowd(0.4, cbf=False, count=8)))


# slow tier: the crowd's reference and the per-step instance take about a minute to build
# (tests/test_conformance.py runs the filter against NumPy in both launches in the fast tier)
@pytest.mark.slow
@pytest.mark.parametrize("launch", ["fused_loop", "per_step"])
def test_taichi_equals_numpy_on_a_crowded_cbf_run(launch, crowd_reference):
    ref, nominal = crowd_reference
    ti = simulate(_crowd(0.4, launch=launch, count=8))
    assert np.abs(ti.u - nominal.u).max() > 1e-2  # the filter acted
    # measured: 1.4e-17 m through 0.5 s, 2.5e-16 through 1.75 s (docs/collisions.md)
    np.testing.assert_allclose(ti.agents, ref.agents, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ti.u, ref.u, rtol=0, atol=1e-10)
    assert ti.stats["cbf_infeasible_steps"] == ref.stats["cbf_infeasible_steps"]


@pytest.mark.slow  # the crowd's reference (see above)
def test_leader_priority_leaves_the_leader_unfiltered_and_taichi_equals_numpy(crowd_reference):
    section = dict(CBF, leader_priority=True)
    ti = simulate(_crowd(0.4, cbf=section, count=8))
    ref = simulate(_crowd(0.4, cbf=section, backend="numpy", count=8))
    assert np.abs(ti.u[:, 1:] - crowd_reference[1].u[:, 1:]).max() > 1e-2  # followers filtered
    np.testing.assert_allclose(ti.agents, ref.agents, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ti.u, ref.u, rtol=0, atol=1e-10)
    assert ti.stats["cbf_infeasible_steps"] == ref.stats["cbf_infeasible_steps"]
    # the leader's input is (21) itself: its row of du is never changed
    assert "observers.leader.kappa" not in " ".join(ti.summary.get("warnings", []))


@pytest.mark.slow
def test_taichi_equals_numpy_through_the_relaxed_steps():
    # the least shift found exactly on both sides (vertices against a linear programme)
    ti = simulate(_crowd(2.5))
    ref = simulate(_crowd(2.5, backend="numpy"))
    assert ti.stats["cbf_infeasible_steps"] == ref.stats["cbf_infeasible_steps"] > 0
    np.testing.assert_allclose(ti.stats["cbf_max_relaxation"], ref.stats["cbf_max_relaxation"],
                               rtol=1e-12)
    np.testing.assert_allclose(ti.agents, ref.agents, rtol=0, atol=1e-12)  # measured 9.7e-15
    np.testing.assert_allclose(ti.u, ref.u, rtol=0, atol=1e-11)  # measured 1.3e-13


def _head_on(cbf: bool):
    raw = paper()
    raw["target"] = {"p0": [0.0, 0.0], "v0": [0.0, 0.0], "a0": [0.0, 0.0]}
    raw["leader"] = {"p0": [-2.0, 0.02]}
    raw["followers"] = {"count": 1, "p0": [[2.0, -0.02]]}
    raw["topology"] = {"kind": "ring", "pinned": [1]}
    raw["controller"].update(l=1.0, theta0=0.0)  # the leader's slot (1, 0), the follower's (-1, 0)
    raw["integration"].update(scheme="explicit", t_final=6.0, record_interval=5)
    raw["vehicle"] = {"radius": 0.1}
    if cbf:  # without it: proximity measured (the vehicle section), no avoidance
        raw["safety"] = dict(CBF, avoid_target=False)
    raw.pop("output", None)
    return load_config(raw)


def test_a_head_on_pair_never_comes_closer_than_two_radii():
    free = simulate(_head_on(False))
    assert free.stats["collision_steps"] > 0  # without the filter they collide
    res = simulate(_head_on(True))
    assert res.stats["collision_steps"] == 0
    assert res.stats["collision_min_distance"] > 0.2
    assert _pairwise_min(res, target=False) > 0.2  # the target is no obstacle here


def test_a_crowded_start_never_comes_closer_than_two_radii():
    free = simulate(_crowd(6.0, cbf=False, record=50))
    assert free.stats["collision_steps"] > 0
    res = simulate(_crowd(6.0, record=50))
    assert res.stats["collision_steps"] == 0
    assert res.stats["collision_min_distance"] > 0.2
    assert _pairwise_min(res) > 0.2
    assert res.summary["collisions"]["filter"]["infeasible_steps"] == \
        res.stats["cbf_infeasible_steps"]


@pytest.mark.slow
def test_a_crowded_start_stays_collision_free_for_longer():
    for count in (12, 30):
        res = simulate(_crowd(20.0, count=count, record=100))
        assert res.stats["collision_steps"] == 0, count
        assert res.stats["collision_min_distance"] > 0.2, count
