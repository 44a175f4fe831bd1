"""The bench's Numba peer computes the engine's step; integration.precision and integration.arch."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ti_encircle import load_config, simulate
from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.errors import ConfigError, SimulationError

from ti_encircle.problem.build import build_problem
from ti_encircle.config.scenarios import paper
from ti_encircle.topology import build_topology

from conftest import CONFIGS

PAPER = {**paper(), "integration": {"scheme": "explicit", "dt": 1e-4, "t_final": 0.2, "record_interval": 10}}


def scenario(**sections):
    """The paper scenario as a dict, with whole sections replaced."""
    cfg = {k: (dict(v) if isinstance(v, dict) else v) for k, v in PAPER.items()}
    cfg.update(sections)
    cfg["integration"] = {"scheme": "explicit", **cfg["integration"]}  # the peer's scheme
    return cfg


def problem_of(cfg_dict):
    cfg = load_config(cfg_dict)
    return build_problem(cfg, build_topology(cfg))

STATS = ("last_exceed_target", "last_exceed_leader", "peak_abs_u", "substeps_total", "substeps_max")


def _substep_case(m=40, kind="watts_strogatz"):
    return scenario(followers={"count": m, "init": {"distribution": "uniform_box", "seed": 3}},
                    topology={"kind": kind, "pinned": {"evenly_spaced": 3}, "params": {"seed": 1}},
                    observers={"init": {"error": 30.0, "seed": 4},
                               "target": {"alpha": 1.0, "beta": 1.0},
                               "leader": {"gamma": 1.0, "kappa": 1.0}},
                    integration={"dt": 1e-3, "t_final": 0.3, "record_interval": 300})


@pytest.mark.parametrize("case", ["paper", "substeps", "parallel_ring"])
def test_numba_peer_computes_the_engines_step(case):
    pytest.importorskip("numba")
    from ti_encircle.bench.peer_numba import PARALLEL_MIN_AGENTS, run_peer

    if case == "paper":
        cfg = scenario(integration={"dt": 1e-4, "t_final": 0.6, "record_interval": 6000})
    elif case == "substeps":
        cfg = _substep_case()
    else:  # big enough for the peer's prange pass
        cfg = _substep_case(m=PARALLEL_MIN_AGENTS + 100, kind="ring")
        cfg["topology"]["params"] = {}
        cfg["integration"].update(t_final=0.02, record_interval=20)
    pb = problem_of(cfg)
    eng = Engine().run(pb)
    peer = run_peer(pb)
    if case == "substeps":
        assert eng["stats"]["substeps_max"] > 1
    if case == "paper":
        assert 0 < eng["stats"]["last_exceed_target"] < pb.n_steps  # settles inside the run
    # the same operations in the same order (fast-math off on both sides): identical results
    np.testing.assert_array_equal(peer["final_state"][0], eng["final_state"])
    np.testing.assert_array_equal(peer["final_target"][0], eng["final_target"])
    for key in STATS:
        assert peer[key][0] == eng["stats"][key], key


def test_numba_peer_ensemble_matches_the_engine_batch():
    pytest.importorskip("numba")
    from ti_encircle.bench.peer import members_problem
    from ti_encircle.bench.peer_numba import run_peer

    pb = members_problem(3, 3 * 5 * 200)
    eng = Engine().run(pb)
    peer = run_peer(pb)
    np.testing.assert_array_equal(peer["final_state"], eng["final_state"])
    for key in STATS:
        np.testing.assert_array_equal(peer[key], eng["stats"][key], err_msg=key)


def test_numba_peer_on_the_bench_ring_is_the_engines_step_with_any_thread_count():
    # the bench's ring case (floor(sqrt(M)) pinned, dt = 1e-4), the parallel pass over blocks
    numba = pytest.importorskip("numba")
    from ti_encircle.bench.peer import ring_problem
    from ti_encircle.bench.peer_numba import PARALLEL_MIN_AGENTS, run_peer

    pb = ring_problem(1000, 1001 * 30)
    assert pb.n_agents >= PARALLEL_MIN_AGENTS and pb.n_steps == 30
    eng = Engine().run(pb)
    peer = run_peer(pb)
    np.testing.assert_array_equal(peer["final_state"][0], eng["final_state"])
    for key in STATS:
        assert peer[key][0] == eng["stats"][key], key
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)  # other blocks, one thread: the maxima are exact, no order
        one = run_peer(pb)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(one["final_state"], peer["final_state"])


def test_numba_peer_reports_failure():
    pytest.importorskip("numba")
    from ti_encircle.bench.peer_numba import run_peer

    pb = problem_of(scenario(observers={"init": {"error": 300.0, "seed": 0}},
                             integration={"dt": 1e-3, "t_final": 0.1, "substep_limit": 2.0,
                                          "max_substeps": 2, "record_interval": 100}))
    with pytest.raises(SimulationError, match="sub-steps"):
        run_peer(pb)


def test_f32_state_is_close_to_f64_and_settles_within_one_percent():
    over = ["integration.scheme=explicit", "integration.dt=1e-4", "integration.t_final=14.0",
            "integration.record_interval=1000"]  # the leader observer settles at ~11 s (and must dwell 1.4 s)
    base = simulate(CONFIGS / "paper.yaml", overrides=over)
    f32 = simulate(CONFIGS / "paper.yaml", overrides=over + ["integration.precision=f32"])
    for key in ("target_observer", "leader_observer"):
        t64, t32 = base.summary["settling_time"][key], f32.summary["settling_time"][key]
        assert t64 is not None and t32 is not None, key
        assert abs(t32 - t64) <= 0.01 * t64, (key, t64, t32)
    # stored in float32, computed in float64: the sliding-mode chattering amplifies the rounding
    # (docs/model.md, "Precision")
    np.testing.assert_allclose(f32.agents[:, :, :2], base.agents[:, :, :2], rtol=0, atol=1e-2)
    assert f32.final_state.dtype == np.float64


def test_f32_keeps_the_target_in_float64():
    # the target has no feedback: a float32 store would drop part of every increment dt v_T for
    # good (5 cm over the paper's 30 s; frozen 1e4 m from the origin, experiments/precision/)
    from ti_encircle.backends.taichi.schemes import RunBuffers

    buf = RunBuffers(problem_of(scenario()), np.float32)
    assert buf.state.dtype == np.float32 and buf.target.dtype == np.float64
    over = ["integration.precision=f32", "integration.t_final=0.05"]
    f32 = simulate(scenario(), overrides=over)
    f64 = simulate(scenario(), overrides=over[1:])
    np.testing.assert_array_equal(f32.target, f64.target)  # its motion is exact, not rounded


@pytest.mark.parametrize("shift,dt,warned", [(0.0, 1e-4, False), (0.0, 1e-5, True), (1e3, 1e-4, True)])
def test_f32_warns_where_float32_spacing_meets_the_step_increment(shift, dt, warned):
    from ti_encircle.problem.scheme_choice import choose_scheme

    cfg = scenario(integration={"dt": dt, "t_final": 30.0, "record_interval": 100,
                                "precision": "f32"},
                   target={**PAPER["target"], "p0": [shift, shift]})
    cfg = load_config(cfg)
    text = [w for w in choose_scheme(cfg, build_topology(cfg)).warnings if "float32's spacing" in w]
    assert bool(text) == warned, text
    if warned:
        assert text[0].startswith("integration.precision: f32")
    f64 = load_config({**scenario(target={**PAPER["target"], "p0": [shift, shift]}),
                       "integration": {"scheme": "explicit", "dt": dt, "t_final": 30.0}})
    assert not [w for w in choose_scheme(f64, build_topology(f64)).warnings if "float32" in w]


def test_f32_launches_agree_and_differ_from_f64():
    pb = problem_of(_substep_case())
    a = Engine(launch="fused_loop", precision="f32").run(pb)
    b = Engine(launch="per_step", precision="f32").run(pb)
    c = Engine(precision="f64").run(pb)
    np.testing.assert_array_equal(a["final_state"], b["final_state"])
    assert a["stats"] == b["stats"]
    assert not np.array_equal(a["final_state"], c["final_state"])  # the storage really is float32
    np.testing.assert_array_equal(a["final_state"], a["final_state"].astype(np.float32))


@pytest.mark.parametrize("changes,where", [
    ({"scheme": "implicit", "precision": "f32"}, "integration.precision: f32 is available for the explicit"),
    ({"scheme": "auto", "precision": "f32"}, "scheme auto may pick it"),
    ({"backend": "numpy", "precision": "f32"}, "integration.precision: the numpy reference"),
    ({"backend": "numpy", "arch": "cuda"}, "integration.arch: 'cuda' applies to the taichi backend"),
    ({"arch": "tpu"}, "integration.arch"),
    ({"precision": "f16"}, "integration.precision"),
])
def test_precision_and_arch_are_checked_before_running(changes, where):
    cfg = scenario()
    cfg["integration"].update(changes)
    with pytest.raises(ConfigError, match=where.replace("(", r"\(")):
        load_config(cfg)


def test_a_missing_gpu_arch_is_a_clear_cli_error(tmp_path):
    # a fresh process: asking Taichi for an arch re-initialises it (every kernel recompiles)
    cmd = [sys.executable, "-m", "ti_encircle.cli", "run", str(CONFIGS / "paper.yaml"), "--quiet", "--no-figures",
           "--out", str(tmp_path), "--set", "integration.t_final=0.01", "--set", "integration.arch=cuda"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if proc.returncode == 0:
        pytest.skip("this machine has CUDA")
    assert proc.returncode == 2, proc.stderr
    assert "integration.arch: 'cuda' is not available on this machine" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("argv,msg", [
    (["--members", "-1"], "--members: -1 is out of range; give a value from 0"),
    (["--threads", "0"], "--threads: 0 is out of range; give a value from 1"),
])
def test_bench_peer_refuses_bad_options(argv, msg, capsys, tmp_path):
    from ti_encircle.cli.main import main

    assert main(["bench", "--peer", "numba", "--sizes", "4", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert msg in err and "Traceback" not in err
    assert not list(tmp_path.iterdir())  # refused before anything ran or was written
