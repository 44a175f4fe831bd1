"""The study core (ti_encircle.studies): validation, the runner, the metric row, the table helpers."""

from __future__ import annotations

import math

import pytest

from ti_encircle.errors import ConfigError, SimulationError
from ti_encircle.studies.executors import CaseSpec
from ti_encircle.studies.cases import duplicate_lines, problem_lines, validate_cases
from ti_encircle.studies.rows import flatten_summary, metric_row
from ti_encircle.studies.runner import run_cases, run_local
from ti_encircle.studies.tabulate import csv_text, fmt_time, stats


def _task(config, fail_on=()):
    if config["n"] in fail_on:
        raise SimulationError(f"case {config['n']} diverged")
    return config["n"] * 10


SPECS = [CaseSpec(f"k{i}", _task, {"n": i}, args=((1,),)) for i in range(4)]


def test_runner_continues_past_a_failure_and_skips_finished_keys():
    seen = []
    failed = run_cases(SPECS, seen.append, skip={"k3"}, on_failure="continue")
    assert [o.key for o in seen] == ["k0", "k1", "k2"]
    assert [o.value for o in seen if o.ok] == [0, 20]
    assert [o.key for o in failed] == ["k1"] and "diverged" in failed[0].error


def test_runner_aborts_at_the_first_failure():
    seen = []
    with pytest.raises(SimulationError, match="case 1 diverged"):
        run_cases(SPECS, seen.append, on_failure="abort")
    assert [o.key for o in seen] == ["k0"]
    with pytest.raises(ValueError, match="custom k1"):
        run_cases(SPECS, seen.append, on_failure="abort", abort=lambda o: ValueError(f"custom {o.key}"))
    with pytest.raises(ValueError, match="on_failure"):
        run_cases(SPECS, seen.append, on_failure="retry")


def test_run_local_records_errors_and_goes_on():
    errs = []
    done = run_local([0, 1, 2], lambda n: _task({"n": n}, fail_on=(1,)), lambda n, e: errs.append((n, str(e))))
    assert done == [0, 20] and errs == [(1, "case 1 diverged")]


def test_validation_collects_every_problem_once_naming_the_cases():
    def bad(msg):
        raise ConfigError([msg, "shared problem"])

    built, problems, n = validate_cases([("a", lambda: 1), ("b", lambda: bad("b only")),
                                         ("c", lambda: bad("c only"))])
    assert built == [("a", 1)] and n == 3
    assert problem_lines(problems, n) == ["b: b only", "b; c: shared problem", "c: c only"]
    _, problems, n = validate_cases([("a", lambda: bad("x")), ("b", lambda: bad("x"))])
    assert problem_lines(problems, n) == ["every case: x", "every case: shared problem"]
    assert problem_lines(problems, n, every="") == ["x", "shared problem"]
    assert duplicate_lines([("a", "k"), ("b", "j"), ("c", "k")]) == ["c: the same resolved configuration as a"]


SUMMARY = {"settling_time": {"target_observer": 1.5, "leader_observer": None}, "lambda_min_H": 0.2,
           "topology": {"kind": "ring", "n_edges": 4, "pinned": [1, 3]}, "config": {"x": 1},
           "versions": {}, "bounds_note": "", "wall_time": {"run_s": 0.1}}


def test_one_metric_row_with_dotted_names():
    flat = flatten_summary(SUMMARY)
    assert flat["settling_time.leader_observer"] is None and flat["topology.n_pinned"] == 2
    assert not any(k.startswith(("config", "versions", "bounds_note")) for k in flat)
    row = metric_row(SUMMARY, ["settling_time.target_observer", "topology.n_edges", "wall_time.compile_s"],
                     {"wall_time.compile_s": 0.0})
    assert row == {"settling_time.target_observer": 1.5, "topology.n_edges": 4, "wall_time.compile_s": 0.0}


def test_compare_rows_use_the_sweeps_names():
    """Every metric a compare row holds is named as in a sweep's row (or is compare's own)."""
    from ti_encircle.studies.compare import ROW_METRICS

    sweep_names = set(flatten_summary({**SUMMARY, "n_followers": 4, "final": {"distance_error_max": 0.1}}))
    shared = {"settling_time.target_observer", "settling_time.leader_observer", "lambda_min_H",
              "topology.n_edges", "topology.n_pinned", "wall_time.run_s", "final.distance_error_max"}
    assert shared <= set(ROW_METRICS) and shared <= sweep_names
    assert "settling_leader_observer" not in ROW_METRICS


def test_stats_csv_and_never():
    assert stats([3.0, None, 1.0]) == {"median": 3.0, "min": 1.0, "max": None}
    assert stats([1, 2]) == {"median": 1.5, "min": 1, "max": 2}
    assert stats([1.0, math.nan]) == {"median": None, "min": None, "max": None}
    assert fmt_time(None) == "never" and fmt_time(2.5) == "2.5 s" and fmt_time(0.1234567, ".3g", "") == "0.123"
    assert fmt_time(None, never="never (x)") == "never (x)"
    assert csv_text([{"a": 0.1, "b": None}, {"a": 1, "c": [1, 2]}]) == "a,b,c\n0.1,,\n1,,\"[1,2]\"\n"
