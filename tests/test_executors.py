"""Executors without a cluster: chunk planning, the in-process path, ensemble splits, messages.

The Dask cluster tests are in ``tests/test_distributed.py``.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from ti_encircle import load_config, simulate
from ti_encircle.cli.main import main
from ti_encircle.studies.ensemble_split import member_chunks, simulate_split
from ti_encircle.studies.executors import (CHUNKS_PER_WORKER, MAX_CHUNK_COST, CaseSpec,
                                           InProcessExecutor, MissingDependencyError,
                                           executor_from_args, plan_chunks)

ENSEMBLE = "ensemble={size: 7, seed: 2, perturb: {observer_error: [0.01, 1000.0], follower_offset: 0.5}}"
SHORT = ["integration.t_final=1.0", "integration.dt=1e-3", "integration.record_interval=20"]
#: wall-time entries: the only ones that may differ between executors
WALL = ("wall_time", "agent_steps_per_s")


def _specs(costs):
    return [CaseSpec(f"c{i}", "sweep_case", {}, cost=c) for i, c in enumerate(costs)]


def test_short_cases_travel_in_chunks_long_ones_alone():
    costs = [1e5] * 400 + [4e7, 3e7]
    chunks = plan_chunks(_specs(costs), n_workers=2)
    keys = [s.key for c in chunks for s in c]
    assert sorted(keys) == sorted(f"c{i}" for i in range(len(costs)))  # each case exactly once
    assert [s.key for s in chunks[0]] == ["c400"] and [s.key for s in chunks[1]] == ["c401"]
    short = [c for c in chunks if all(s.cost == 1e5 for s in c)]
    assert all(sum(s.cost for s in c) <= MAX_CHUNK_COST for c in short)
    assert all(len(c) > 1 for c in short)  # many short cases per chunk, not one task each
    tot = [sum(s.cost for s in c) for c in chunks]
    assert tot == sorted(tot, reverse=True)  # heaviest first
    for c in chunks:  # chunks keep the cases' order
        idx = [int(s.key[1:]) for s in c]
        assert idx == sorted(idx)


def test_a_few_cases_are_spread_over_the_workers():
    chunks = plan_chunks(_specs([3e6] * 8), n_workers=2)
    assert len(chunks) == 8  # each ~3 s case alone: both workers stay busy
    chunks = plan_chunks(_specs([1e3] * 100), n_workers=2)
    assert len(chunks) >= CHUNKS_PER_WORKER * 2 - 1
    assert plan_chunks([], 2) == []


def test_member_chunks_cover_the_ensemble():
    for size, n in ((7, 3), (7, 7), (7, 20), (1, 4), (100, 8)):
        chunks = member_chunks(size, n)
        assert [m for r in chunks for m in r] == list(range(size))
        assert len(chunks) <= min(size, n)


def test_in_process_executor_yields_in_order_and_turns_errors_into_outcomes():
    def task(config, x):
        if x < 0:
            from ti_encircle.errors import SimulationError

            raise SimulationError(f"bad {x}")
        return config["a"] + x

    specs = [CaseSpec("p", task, {"a": 1}, (2,)), CaseSpec("n", task, {"a": 1}, (-1,))]
    out = list(InProcessExecutor().run(specs))
    assert [o.key for o in out] == ["p", "n"]
    assert out[0].ok and out[0].value == 3 and out[0].worker == "local"
    assert not out[1].ok and out[1].error == "bad -1" and out[1].error_type == "SimulationError"


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_split_ensemble_equals_the_whole_run(configs_dir, scheme):
    cfg = load_config(configs_dir / "paper.yaml", [ENSEMBLE, *SHORT, f"integration.scheme={scheme}"])
    whole = simulate(cfg)
    ref = {k: v for k, v in whole.summary.items() if k not in WALL}
    for n in (1, 3, 7):
        split = simulate_split(cfg, InProcessExecutor(), n_chunks=n)
        for name in ("target", "agents", "u", "s", "target_obs_error", "leader_obs_error",
                     "final_state"):
            np.testing.assert_array_equal(getattr(split, name), getattr(whole, name), err_msg=name)
        for k, v in whole.stats.items():
            np.testing.assert_array_equal(split.stats[k], v, err_msg=k)
        assert {k: v for k, v in split.summary.items() if k not in WALL} == ref


def test_split_ensemble_failure_names_the_member_of_the_whole_ensemble(configs_dir):
    # a huge dt makes the explicit scheme blow up; member numbers are the whole ensemble's
    cfg = load_config(configs_dir / "paper.yaml", [ENSEMBLE, "integration.scheme=explicit", "integration.t_final=1.0",
                                                   "integration.dt=0.01", "integration.record_interval=1",
                                                   "integration.max_substeps=1"])
    with pytest.raises(Exception) as whole:
        simulate(cfg)
    assert "(ensemble member 2)" in str(whole.value)  # member 2 starts 118 m off
    for n in (3, 7):  # member 2 is the first of its chunk / alone in it
        with pytest.raises(type(whole.value)) as split:
            simulate_split(cfg, InProcessExecutor(), n_chunks=n)
        assert str(split.value) == str(whole.value)


def test_missing_dask_is_a_clear_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError

    class Args:
        workers, scheduler = 2, None

    with pytest.raises(MissingDependencyError, match=r"ti_encircle\[distributed\]"):
        executor_from_args(Args)
    exp = tmp_path / "e.yaml"
    exp.write_text(f"base: {{config: {configs_path()}}}\ncases: [{{followers.count: 4}}]\n")
    assert main(["sweep", str(exp), "--out", str(tmp_path / "o"), "--workers", "2"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'ti_encircle[distributed]'" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()  # refused before anything ran or was written


def configs_path():
    from pathlib import Path

    return Path(__file__).resolve().parent.parent / "configs" / "paper.yaml"


def test_bad_executor_options(tmp_path, capsys):
    assert main(["sweep", "x.yaml", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "not allowed with argument" in capsys.readouterr().err
    exp = tmp_path / "e.yaml"
    exp.write_text(f"base: {{config: {configs_path()}}}\ncases: [{{followers.count: 4}}]\n")
    assert main(["sweep", str(exp), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert "--workers: need at least 1 worker process, got 0" in capsys.readouterr().err
    # run --workers splits an ensemble; a scenario without one is refused before anything runs
    assert main(["run", str(configs_path()), "--workers", "2", "--out", str(tmp_path / "r")]) == 2
    assert "no ensemble section" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
