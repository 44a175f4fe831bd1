"""The implicit scheme parallel over agents (issue 31, item 3): the same solution as the NumPy
reference and the member-parallel kernel, an ensemble member equal to its own run, results that
do not depend on the number of threads, and the rule that picks it.

Small swarms take the member-parallel kernel; the tests lower ``AGENTS_MIN_FOLLOWERS`` so that a
ring of a few dozen followers (pinned once: the Newton steps and many CG iterations engage) takes
the agents-parallel steps, whose blocks of followers then are one or a few.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ti_encircle import load_config, simulate
from ti_encircle.backends.taichi import implicit_agents
from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.backends.taichi.schemes import SCHEMES
from ti_encircle.problem.batch import batch_problem
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology

from test_implicit_solver import hard_ring

ROOT = Path(__file__).resolve().parent.parent


def problem(raw):
    raw["integration"]["record_interval"] = 1
    cfg = load_config(raw)
    return build_problem(cfg, build_topology(cfg))


@pytest.fixture
def over_agents(monkeypatch):
    monkeypatch.setattr(implicit_agents, "AGENTS_MIN_FOLLOWERS", 2)


def three_runs(raw):
    """A run over agents, over members and the NumPy reference's."""
    low = implicit_agents.AGENTS_MIN_FOLLOWERS
    try:
        implicit_agents.AGENTS_MIN_FOLLOWERS = 2
        agents = simulate(raw)
    finally:
        implicit_agents.AGENTS_MIN_FOLLOWERS = low
    members = simulate(raw)
    raw["integration"]["backend"] = "numpy"
    return agents, members, simulate(raw)


@pytest.mark.slow  # fresh compiles of both kernels: 90 s on the loaded machine; the fast tier's
# agents-path case is test_each_member_equals_its_own_run
def test_agents_agree_with_the_numpy_reference_and_the_member_kernel():
    """A ring of 24 pinned once (one block), 1 s."""
    _agree(*three_runs(hard_ring(24, 1.0)))


@pytest.mark.slow
def test_agents_agree_across_blocks():
    """A ring of 300 pinned at two followers: two blocks, the preconditioner cut between them."""
    raw = hard_ring(300, 0.2)
    raw["topology"]["pinned"] = [1, 151]
    _agree(*three_runs(raw))


def _agree(agents, members, ref):
    for r in (agents, members, ref):
        assert r.stats["unconverged_steps"] == 0
    assert agents.summary["implicit"]["cg_iterations_mean"] > 1  # the solve did work
    for other in (ref, members):  # within the solver's tolerance (1e-12 a step), not bit-equal
        assert np.max(np.abs(agents.agents - other.agents)) < 1e-8
        assert np.max(np.abs(agents.target_obs_error - other.target_obs_error)) < 1e-8
        assert np.max(np.abs(agents.leader_obs_error - other.leader_obs_error)) < 1e-8
        assert np.max(np.abs(agents.u - other.u)) < 1e-6


@pytest.mark.slow  # compiles the agents path's kernels (the fast tier checks its rule)
def test_each_member_equals_its_own_run(over_agents):
    raw = hard_ring(40, 0.3)
    raw["ensemble"] = {"size": 3, "seed": 3, "perturb": {"observer_error": [0.1, 50.0]}}
    cfg = load_config(raw)
    pb = batch_problem(build_problem(cfg, build_topology(cfg)), cfg.ensemble)
    batch = Engine().run(pb)
    assert len(set(batch["stats"]["cg_total"].tolist())) > 1  # the members differ
    for b in range(3):
        one = replace(pb, batch=1, state0=pb.state0[b:b + 1], target0=pb.target0[b:b + 1],
                      params=pb.params[b:b + 1], leader_offset=pb.leader_offset[b:b + 1])
        alone = Engine().run(one)
        for key in ("agents", "u", "target_obs_error", "leader_obs_error", "final_state"):
            np.testing.assert_array_equal(batch[key][b], alone[key], err_msg=f"{key}, member {b}")
        for key in ("newton_total", "cg_total", "sweeps_total"):
            assert batch["stats"][key][b] == alone["stats"][key], (key, b)


def test_the_rule_that_picks_the_agents_steps(monkeypatch):
    assert implicit_agents.AGENTS_MIN_FOLLOWERS == 3000  # the default (docs/model.md)
    monkeypatch.setattr(implicit_agents, "AGENTS_MIN_FOLLOWERS", 30)
    scheme = SCHEMES["implicit"]

    def agents(raw):
        buf = scheme.buffers(problem(raw), np.float64, "fused_loop")
        return implicit_agents.uses_agents(buf), buf

    assert agents(hard_ring(30, 0.01))[0]
    assert not agents(hard_ring(29, 0.01))[0]
    assert not agents(hard_ring(30, 0.01, implicit_solver="gauss_seidel"))[0]
    raw = hard_ring(30, 0.01)
    raw["disturbance"] = {"kind": "constant", "bound": 0.5, "seed": 1}
    use, buf = agents(raw)
    assert buf.key != () and not use


def _run_with_threads(threads: int) -> dict:
    code = (
        "import json, sys, numpy as np\n"
        "sys.path.insert(0, 'tests')\n"
        "from ti_encircle.backends.taichi.engine import ensure_taichi\n"
        f"ensure_taichi('cpu', threads={threads})\n"
        "from ti_encircle.backends.taichi import implicit_agents\n"
        "implicit_agents.AGENTS_MIN_FOLLOWERS = 2\n"
        "from ti_encircle import simulate\n"
        "from test_implicit_solver import hard_ring\n"
        "r = simulate(hard_ring(1200, 0.05))\n"
        "print(json.dumps({'final': r.final_state.tolist(), 'cg': r.summary['implicit']['cg_iterations_mean']}))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.slow
def test_the_result_does_not_depend_on_the_threads():
    """Five blocks of followers: the dot products are summed per block, then over the blocks in
    block order, so one thread and two give the same bits."""
    one, two = _run_with_threads(1), _run_with_threads(2)
    assert one["cg"] > 1
    assert one["final"] == two["final"]
