"""Every bound printed, saved and drawn with its hypotheses checked (issue 28, item 1)."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import PAPER
from ti_encircle import load_config, simulate
from ti_encircle.problem.bound_checks import bound_checks, bound_text, does_not_apply
from ti_encircle.cli.main import format_summary

SHORT = {"integration.backend": "numpy", "integration.scheme": "implicit",
         "integration.dt": 1e-3, "integration.t_final": 0.05, "integration.record_interval": 5}


@pytest.fixture(scope="module")
def paper_short():
    return simulate(PAPER, overrides=SHORT)


def test_the_paper_scenario_says_t2max_does_not_apply_and_why(paper_short):
    b = paper_short.summary["bounds"]
    assert b["T2_max"]["applies"] is False
    assert b["T2_max"]["kappa_a_min"] == 0.5
    assert 10.0 < b["T2_max"]["r_sup_input"] < 11.4  # r max|u_0| over 0.05 s (11.4 over 30 s)
    assert "Assumption 2.2" in b["T2_max"]["reason"]
    assert b["T2_max"]["value"] == paper_short.summary["T2_max"]  # kept, flagged
    assert b["T1_max"]["applies"] is True  # the target (2) has no input
    text = format_summary(paper_short.summary)
    assert "T2max (17) does not apply: kappa_a,min = 0.5 <= r sup|u_0| = 11.1" in text
    assert "T1max (11) applies: no input to absorb" in text


def test_the_figure_leaves_a_bound_that_does_not_apply_undrawn(paper_short):
    from ti_encircle.plots.result_figures import drawn_bound

    value, note = drawn_bound(paper_short, "T2_max")
    assert value is None and "does not apply" in note
    assert drawn_bound(paper_short, "T1_max") == (paper_short.t1_max, "")
    fig = paper_short.plot()["leader_observer_errors"]
    assert "does not apply" in fig.axes[0].get_title()


def test_kappa_that_dominates_the_leader_input_makes_t2max_apply():
    cfg = load_config(PAPER, {"observers.leader.kappa": 20.0})
    b = bound_checks(cfg, 0.1864, 37.8, 10.0, np.array([[2.0, -1.0], [0.5, 0.1]]))
    assert b["T2_max"]["applies"] is True
    assert b["T2_max"]["input_margin"] == pytest.approx(20.0 / (cfg.model.r * 2.0))
    b = bound_checks(cfg, 0.1864, 37.8, 10.0, np.array([[4.0, 0.0]]))  # r 4 = 22.8 > 20
    assert b["T2_max"]["applies"] is False


def test_other_hypotheses_flag_both_bounds():
    cfg = load_config(PAPER, {"observers.leader.kappa": 20.0, "observers.leader.printed_plus_r": True})
    b = bound_checks(cfg, 0.1864, 37.8, 10.0, np.zeros((3, 2)))
    assert b["T2_max"]["applies"] is False and "printed_plus_r" in b["T2_max"]["reason"]
    cfg = load_config(PAPER, {"target.input": {"constant": [3.0, 0.0]}})
    b = bound_checks(cfg, 0.1864, 37.8, 75.6, np.zeros((3, 2)))
    assert b["T1_max"]["applies"] is False  # beta_a,min = 1 < r 3
    assert "u_T" in b["T1_max"]["reason"]


def test_sweep_rows_and_table_flag_the_bound(paper_short):
    from ti_encircle.studies.rows import flatten_summary
    from ti_encircle.studies.sweep import markdown_table

    row = {"status": "ok", **flatten_summary(paper_short.summary), "wall_time.total_s": 1.0}
    assert row["bounds.T2_max.applies"] is False and row["bounds.T1_max.applies"] is True
    assert "does not apply" in row["bounds.T2_max.reason"]
    table = markdown_table([row], [])
    assert "75.6 (does not apply)" in table and "37.8 (does not apply)" not in table
    assert does_not_apply(paper_short.summary, "T2_max")
    assert bound_text({}, "T2_max") == ""


def test_compare_marks_a_bound_that_does_not_apply():
    from ti_encircle.studies import compare
    from ti_encircle.studies.compare_table import format_table

    sets = ["integration.backend=numpy", "integration.t_final=0.05", "integration.dt=1e-3"]
    runs = compare.build_runs(None, compare.parse_topologies("ring"), n_followers=4, n_seeds=1,
                              sets=sets + ["observers.leader.kappa=0.5"])
    res = compare.run_compare(runs)
    assert res.runs[0].row["bounds.T2_max.applies"] is False
    assert res.table[0]["bounds_apply"] == {"T1_max": True, "T2_max": False}
    line = format_table(res).splitlines()[3]
    t2 = f"{res.table[0]['T2_max']['median']:.4g}"
    assert f"{t2}*" in line
    assert "* where the bound does not apply" in format_table(res)


def test_validate_says_the_bound_is_checked_on_the_run(capsys):
    from ti_encircle.cli.main import main

    assert main(["validate", str(PAPER)]) == 0
    out = capsys.readouterr().out
    assert "T2max (17) applies only if kappa_a,min = 0.5 > r sup|u_0|" in out


def test_the_compare_figure_names_a_bound_that_does_not_apply():
    from ti_encircle.studies import compare
    from ti_encircle.plots.compare import _plot_settling

    sets = ["integration.backend=numpy", "integration.t_final=0.05", "integration.dt=1e-3"]
    runs = compare.build_runs(None, compare.parse_topologies("ring"), n_followers=4, n_seeds=1,
                              sets=sets + ["observers.leader.kappa=0.5"])
    fig = _plot_settling(compare.run_compare(runs))
    assert any(t.get_text() == "does not apply" for t in fig.axes[0].texts)


def test_imperfect_communication_flags_both_bounds():
    cfg = load_config(PAPER, {"observers.leader.kappa": 20.0, "integration.scheme": "explicit",
                              "communication": {"delay": 0.002}})
    b = bound_checks(cfg, 0.1864, 37.8, 10.0, np.zeros((3, 2)))
    for key in ("T1_max", "T2_max"):
        assert b[key]["applies"] is False and "Assumption 2.1" in b[key]["reason"]
