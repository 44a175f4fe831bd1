"""The NumPy reference's implicit solve converges where the Taichi scheme does (issue 28, item 5).

A ring pinned once needs O(M^2) observer sweeps a step: on main the reference stopped at the
1,000-sweep cap at every step of a ring of 200 followers (dt = 1e-4) and said so only in a printed
line. With Newton steps after the first sweeps (:mod:`ti_encircle.backends.numpy.observer_newton`)
every step converges, and a step that does not is in ``summary.json``'s ``warnings`` and in the
sweep rows. (Measured: a ring of 1,000 followers pinned once, dt = 1e-4, 100 steps: the reference
now ends 5e-12 m from the Taichi run, where it was 9.7e-2 m away.)
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import PAPER, TINY
from ti_encircle import simulate
from ti_encircle.backends.numpy.observer_newton import NEWTON_AFTER_SWEEPS
from ti_encircle.studies.rows import flatten_summary

RING = {**TINY, "topology.kind": "ring", "topology.pinned": [1], "integration.dt": 1e-4,
        "integration.record_interval": 1, "integration.backend": "numpy"}


def test_a_ring_of_200_pinned_once_converges_at_every_step():
    res = simulate(PAPER, overrides={**RING, "followers.count": 200, "integration.t_final": 5e-4})
    imp = res.summary["implicit"]
    assert imp["unconverged_steps"] == 0
    assert NEWTON_AFTER_SWEEPS < imp["sweeps_max"] < 200  # Newton did the work, the sweeps could not
    assert not any("implicit_max_sweeps" in w for w in res.summary["warnings"])


@pytest.mark.parametrize("backend", ["numpy", "taichi"])
def test_an_unconverged_step_is_in_the_warnings_and_the_sweep_row(backend):
    res = simulate(PAPER, overrides={**TINY, "integration.backend": backend,
                                     "integration.implicit_max_sweeps": 2,
                                     "integration.t_final": 0.05})
    assert res.summary["implicit"]["unconverged_steps"] > 0
    warn = [w for w in res.summary["warnings"] if "implicit_max_sweeps" in w]
    assert len(warn) == 1 and f"{res.summary['implicit']['unconverged_steps']} steps" in warn[0]
    row = flatten_summary(res.summary)
    assert any("implicit_max_sweeps" in w for w in row["warnings"])


@pytest.mark.slow
def test_the_reference_and_the_engine_agree_on_a_ring_of_300_pinned_once():
    ov = {**RING, "followers.count": 300, "integration.t_final": 2e-3}
    ref = simulate(PAPER, overrides=ov)
    eng = simulate(PAPER, overrides={**ov, "integration.backend": "taichi"})
    assert ref.summary["implicit"]["unconverged_steps"] == 0
    assert eng.summary["implicit"]["unconverged_steps"] == 0
    np.testing.assert_allclose(ref.agents, eng.agents, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ref.final_state, eng.final_state, rtol=0, atol=1e-8)
