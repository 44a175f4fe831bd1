"""The Taichi engine against the independent NumPy reference (the same discrete scheme).

Tolerance, and why. Both backends evaluate the same formulas in float64 without fast-math; they
differ only in the order of the neighbour sums of (9) and (16) (a gather over the CSR row of
``o_i - o_j`` in the kernels, ``H @ o - a0 ref`` in SciPy), i.e. by a few ulp of the observer
states. Every other operation is the same IEEE sequence. A rounding difference can change the
result of a sign term only when its argument is itself at rounding level; then the states jump
apart by at least 2 * beta * h (>= 1e-4 m here). So there are two regimes and nothing between
them: agreement to ~1e-12 (what we assert: 1e-9 relative to the size of the state), or a
discrete jump many orders larger. Over these horizons (2,000-20,000 steps, including the sub-step
transients of 10-100 m observer errors) no such flip occurs, so the sub-step counts and the
per-step settling statistics must agree exactly.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from ti_encircle import simulate

FIELDS = ("target", "agents", "u", "s", "target_obs_error", "leader_obs_error", "final_state")


def assert_backends_agree(cfg: dict, rtol: float = 1e-9):
    ti_res = simulate(cfg)
    cfg = copy.deepcopy(cfg)
    cfg.setdefault("integration", {})["backend"] = "numpy"
    np_res = simulate(cfg)
    for name in FIELDS:
        a, b = getattr(ti_res, name), getattr(np_res, name)
        scale = max(1.0, float(np.abs(b).max()))
        np.testing.assert_allclose(a, b, rtol=0, atol=rtol * scale, err_msg=name)
    assert ti_res.stats["substeps_total"] == np_res.stats["substeps_total"]
    assert ti_res.stats["substeps_max"] == np_res.stats["substeps_max"]
    assert ti_res.stats["last_exceed_target"] == np_res.stats["last_exceed_target"]
    assert ti_res.stats["last_exceed_leader"] == np_res.stats["last_exceed_leader"]
    assert ti_res.stats["peak_abs_u"] == pytest.approx(np_res.stats["peak_abs_u"], rel=1e-12)
    fa, fb = ti_res.summary["final"], np_res.summary["final"]
    for key in fa:
        assert fa[key] == pytest.approx(fb[key], rel=1e-6, abs=1e-9), key
    return ti_res, np_res


def test_paper_scenario_agrees(configs_dir):
    """The paper scenario for 3 s (30,000 steps at dt = 1e-4): through the target observer's
    settling and its chattering band."""
    import yaml

    cfg = yaml.safe_load((configs_dir / "paper.yaml").read_text())
    # explicit Euler at dt = 1e-4 (paper.yaml's scheme: auto picks the implicit scheme at 1e-3)
    cfg["integration"].update(t_final=3.0, scheme="explicit", dt=1e-4, record_interval=100)
    ti_res, _ = assert_backends_agree(cfg)
    assert ti_res.settling_time["target_observer"] == pytest.approx(0.4548, abs=1e-3)


def random_case(kind: str, m: int, error: float, seed: int) -> dict:
    params: dict = {"seed": seed} if kind != "ring" else {}
    if kind == "random_geometric":
        params["radius"] = float(min(1.5, 2.5 * np.sqrt(np.log(m) / m)))
    if kind == "watts_strogatz":
        params["k"] = 4 if m > 5 else 2
    gains = 1.0 if m > 5 else "paper"
    return {
        "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2]},
        "leader": {"p0": [-3.0, 2.0], "v0": [1.0, -0.5]},
        "followers": {"count": m,
                      "init": {"distribution": "uniform_box", "box": [[-20, 20], [-20, 20]], "seed": seed}},
        "topology": {"kind": kind, "params": params, "pinned": {"evenly_spaced": max(1, int(np.sqrt(m)))}},
        "observers": {"init": {"error": error, "seed": seed + 1},
                      "target": {"alpha": gains, "beta": gains}, "leader": {"gamma": gains, "kappa": gains}},
        "controller": {"l": max(2.0, m / 10)},
        "integration": {"scheme": "explicit", "dt": 1e-3, "t_final": 2.0, "record_interval": 40},
    }


@pytest.mark.parametrize("kind", ["ring", "watts_strogatz", "random_geometric"])
@pytest.mark.parametrize("m,error", [(5, 100.0), (50, 30.0), (500, 100.0)])
def test_random_cases_agree(kind, m, error):
    ti_res, _ = assert_backends_agree(random_case(kind, m, error, seed=m))
    assert ti_res.stats["substeps_max"] > 1  # the observer errors exercised the sub-step rule
    assert ti_res.n_steps >= 2000


@pytest.mark.parametrize("case", ["paper", "ring20", "rgg30"])
def test_implicit_scheme_agrees(case, configs_dir):
    """The implicit scheme: the Taichi kernel solves each step's observer inclusion by
    over-relaxed Gauss-Seidel in follower order, the reference by Gauss-Seidel over colour
    classes; both stop at a sweep change of 1e-12. The inclusion's solution is unique and the
    projections are Lipschitz (no sign flips), so the trajectories agree to the solver tolerance
    amplified by the graph: 1e-7 of the state's size is asserted."""
    import yaml

    if case == "paper":
        cfg = yaml.safe_load((configs_dir / "paper.yaml").read_text())
        cfg["integration"].update(scheme="implicit", dt=1e-3, t_final=3.0, record_interval=10)
    else:
        kind, m = ("ring", 20) if case == "ring20" else ("random_geometric", 30)
        cfg = random_case(kind, m, 10.0, seed=3)
        cfg["integration"].update(scheme="implicit", dt=1e-2, t_final=2.0, record_interval=5)
    ti_res = simulate(cfg)
    cfg["integration"]["backend"] = "numpy"
    np_res = simulate(cfg)
    assert ti_res.stats["unconverged_steps"] == 0 and np_res.stats["unconverged_steps"] == 0
    for name in FIELDS:
        a, b = getattr(ti_res, name), getattr(np_res, name)
        scale = max(1.0, float(np.abs(b).max()))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-7 * scale, err_msg=name)
    for which in ("target_observer", "leader_observer"):
        a, b = ti_res.settling_time[which], np_res.settling_time[which]
        assert (a is None and b is None) or a == pytest.approx(b, abs=2 * cfg["integration"]["dt"]), which
