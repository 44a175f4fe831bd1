"""The implicit scheme: no chattering band, the same continuous-time behaviour, independent of M."""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config.scenarios import ring_in_disk


def swarm(m: int, scheme: str, dt: float, t_final: float, pinned, gains=1.0, record_dt=0.005) -> dict:
    """A ring of m followers starting in a 5 m disk, observers at 0, uniform gains."""
    return {**ring_in_disk(m, pinned, gains),
            "integration": {"scheme": scheme, "dt": dt, "t_final": t_final,
                            "record_interval": max(1, int(round(record_dt / dt))), "implicit_max_sweeps": 20000}}


#: configs/paper.yaml runs the implicit scheme at dt = 1e-3 (scheme: auto); explicit Euler at 1e-4
EXPLICIT_1E4 = ("integration.scheme=explicit", "integration.dt=1e-4", "integration.record_interval=100")


@pytest.fixture(scope="module")
def paper_implicit(paper_runs):
    return paper_runs("paper.yaml", "integration.scheme=implicit", "integration.dt=1e-3",
                      "integration.record_interval=10")


def test_paper_implicit_has_no_chattering_band(paper_implicit, paper_runs):
    explicit = paper_runs("paper.yaml", *EXPLICIT_1E4)  # explicit Euler at dt = 1e-4
    imp = paper_implicit
    assert imp.stats["unconverged_steps"] == 0 and imp.stats["sweeps_max"] < 1000
    assert imp.target_obs_error[-1].max() < 1e-9
    assert explicit.target_obs_error[-1].max() > 1e-4  # the explicit band at dt = 1e-4
    assert imp.leader_obs_error[-1].max() * 10 < explicit.leader_obs_error[-1].max()
    assert imp.summary["final"]["distance_error_max"] < 2e-2


def test_paper_implicit_matches_fine_explicit_settling(paper_implicit, paper_runs):
    fine = paper_runs("paper.yaml", "integration.scheme=explicit", "integration.dt=1e-5",
                      "integration.record_interval=1000")
    for which in ("target_observer", "leader_observer"):
        a, b = paper_implicit.settling_time[which], fine.settling_time[which]
        assert a == pytest.approx(b, rel=0.03), which


def test_ring_of_100_implicit_converges_and_fine_explicit_agrees():
    pinned = {"evenly_spaced": 4}
    imp = simulate(swarm(100, "implicit", 1e-2, 1.0, pinned))
    t_below = imp.t[np.nonzero(imp.target_obs_error.max(axis=1) >= 1e-3)[0][-1] + 1]
    assert t_below < 1.0
    assert imp.target_obs_error[-1].max() < 1e-9
    # explicit Euler at dt = 1e-6 resolves this observer down to about 1e-4 (its band); above
    # the band the two error curves agree (at dt = 1e-5 the band is already 1e-3).
    exp = simulate(swarm(100, "explicit", 1e-6, 0.6, pinned))
    e_imp = imp.target_obs_error.max(axis=1)
    e_exp = exp.target_obs_error.max(axis=1)
    for t in (0.05, 0.1, 0.2, 0.3, 0.4):
        i, j = np.searchsorted(imp.t, t - 1e-9), np.searchsorted(exp.t, t - 1e-9)
        assert e_imp[i] == pytest.approx(e_exp[j], rel=0.01), t
    t_exp = exp.t[np.nonzero(e_exp >= 1e-2)[0][-1] + 1]
    t_imp = imp.t[np.nonzero(e_imp >= 1e-2)[0][-1] + 1]
    assert abs(t_exp - t_imp) <= 0.011


@pytest.mark.parametrize("m", [4, 100, 500])
def test_implicit_error_does_not_grow_with_m(m):
    """At fixed dt the implicit scheme's error after convergence is at rounding for every M
    (the explicit band, in contrast, grows with the graph: docs/model.md)."""
    res = simulate(swarm(m, "implicit", 1e-2, 2.0, {"evenly_spaced": max(1, m // 25)}))
    assert res.stats["unconverged_steps"] == 0
    assert res.target_obs_error[-1].max() < 1e-9
    assert res.settling_time["target_observer"] is not None and res.settling_time["target_observer"] < 1.5


def test_unconverged_steps_are_reported():
    cfg = swarm(20, "implicit", 1e-2, 0.2, [1])
    cfg["integration"]["implicit_max_sweeps"] = 1
    res = simulate(cfg)
    assert res.stats["unconverged_steps"] > 0
    assert res.summary["implicit"]["unconverged_steps"] == res.stats["unconverged_steps"]
    assert res.summary["implicit"]["unconverged_max_change"] > 0
