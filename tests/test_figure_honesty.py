"""What the figures must say about their data (issue 28): units per level, the transient shown,
coinciding curves named, plain axis labels, the wall time without start-up, fits only where the
data carry them, and every study with its figures."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ti_encircle.studies.fits import MIN_POINTS, TooFewPoints, fit_power_law, power_law_or_table
from ti_encircle.plots.annotate import INSET_LABEL, coincident_groups, settle_time
from ti_encircle.features.observer_components.figures import plot_observer_components
from ti_encircle.plots.run import plot_formation_errors, plot_observer_errors

ROOT = Path(__file__).resolve().parents[1]


def fast_decay(t, m, rate=20.0):
    """Errors that settle to exact zero within the first 0.5 s."""
    rates = rate * (1.0 + 0.3 * np.arange(m))
    err = np.exp(-rates[None, :] * t[:, None])
    err[t > 0.5] = 0.0
    return err


def inset(ax):
    found = [c for c in ax.child_axes if c.get_label() == INSET_LABEL]
    return found[0] if found else None


# ------------------------------------------------------------------ units per level
def test_the_mixed_level_error_is_labelled_with_every_unit():
    t = np.linspace(0.0, 5.0, 50)
    fig = plot_observer_errors(t, np.exp(-t)[:, None] * np.ones((1, 3)) + 1e-3 * np.arange(3), "x")
    ylabel = fig.axes[0].get_ylabel()
    # a max over p, v and a is in m, m/s or m/s^2, whichever level is largest: not "(m)"
    assert "m/s" in ylabel and "m/s$^2$" in ylabel and "largest level" in ylabel


def test_recorded_components_split_the_error_per_level_each_in_its_unit():
    t = np.linspace(0.0, 5.0, 60)
    comp = np.zeros((60, 2, 3, 2))
    comp[:, :, 0, 0] = 3.0 * np.exp(-t)[:, None]  # p: 3 m
    comp[:, :, 1, 1] = 0.5 * np.exp(-2 * t)[:, None] * np.array([1.0, 2.0])  # v
    comp[:, :, 2, 0] = 0.1  # a
    err = np.max(np.linalg.norm(comp, axis=3), axis=2)
    fig = plot_observer_errors(t, err, "x", tol=1e-2, components=comp)
    units = [ax.get_ylabel().rsplit("(", 1)[1] for ax in fig.axes]
    assert units == ["m)", "m/s)", "m/s$^2$)"]
    # each panel draws its level's norm: the p panel starts at 3, the a panel sits at 0.1
    p_line = next(ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("follower"))
    assert np.asarray(p_line.get_ydata())[0] == pytest.approx(3.0)
    a_line = next(ln for ln in fig.axes[2].get_lines() if ln.get_label().startswith("follower"))
    np.testing.assert_allclose(np.asarray(a_line.get_ydata()), 0.1)


# ------------------------------------------------------------------ the transient
def test_a_squeezed_transient_gets_a_zoomed_inset_and_a_spread_one_none():
    t = np.linspace(0.0, 30.0, 3001)
    fig = plot_observer_errors(t, fast_decay(t, 4), "fast", tol=1e-2)
    ins = inset(fig.axes[0])
    assert ins is not None
    lo, hi = ins.get_xlim()
    assert lo == 0.0 and 0.5 <= hi <= 1.5  # the first second, where the error falls
    assert ins.get_yscale() == "log" and len(ins.get_lines()) >= 4
    slow = np.exp(-0.3 * t)[:, None] * np.ones((1, 3)) * np.array([1.0, 1.5, 2.0])
    assert inset(plot_observer_errors(t, slow, "slow", tol=1e-2).axes[0]) is None


def test_the_settling_time_is_read_from_the_data():
    t = np.linspace(0.0, 10.0, 1001)
    e = np.where(t < 2.0, 1.0, 1e-6)
    assert settle_time(t, e) == pytest.approx(2.0, abs=0.02)
    assert settle_time(t, np.full_like(t, 0.3)) is None  # never leaves its late level


def test_component_figure_takes_a_log_time_axis_when_the_transient_is_squeezed():
    t = np.linspace(0.0, 30.0, 1201)
    comp = np.zeros((t.size, 2, 3, 2))
    comp[:, :, 1, 0] = fast_decay(t, 2)
    fig = plot_observer_components(t, comp, "fast")
    assert all(ax.get_xscale() == "symlog" for ax in fig.axes)
    comp[:, :, 1, 0] = np.exp(-0.2 * t)[:, None]
    assert all(ax.get_xscale() == "linear" for ax in plot_observer_components(t, comp, "slow").axes)


# ------------------------------------------------------------------ coinciding curves
def test_coinciding_followers_are_named_in_the_legend_and_a_note():
    t = np.linspace(0.0, 5.0, 100)
    err = np.exp(-t)[:, None] * np.array([1.0, 1.0, 1.0, 5.0])  # followers 1-3 coincide
    fig = plot_observer_errors(t, err, "x")
    ax = fig.axes[0]
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert "followers 1-3 (coincide)" in labels and "follower 4" in labels
    assert any("coincide" in txt.get_text() and "followers 1-3" in txt.get_text() for txt in ax.texts)
    assert len([lab for lab in labels if lab.startswith("follower")]) == 2  # the legend's entries


def test_coincidence_is_judged_at_the_axis_resolution():
    a = np.linspace(1.0, 2.0, 10)
    assert coincident_groups(np.stack([a, a * (1 + 1e-4), a * 1.5], axis=1)) == [[0, 1]]
    assert coincident_groups(np.stack([a, -a], axis=1), log=False) == []


def test_coinciding_components_and_formation_errors_are_declared():
    t = np.linspace(0.0, 5.0, 50)
    comp = np.zeros((50, 3, 3, 2))
    comp[:, :, 0, 0] = np.exp(-t)[:, None]  # every follower the same
    fig = plot_observer_components(t, comp, "x")
    assert any("followers 1-3" in txt.get_text() for txt in fig.axes[0].texts)
    dist = np.tile(np.exp(-t)[:, None], (1, 4))
    fig = plot_formation_errors(t, dist, np.zeros((50, 4)))
    assert "followers 1-3 (coincide)" in [ln.get_label() for ln in fig.axes[0].get_lines()]


# ------------------------------------------------------------------ the ensemble figure
def test_ensemble_error_plot_has_units_and_a_labelled_floor():
    from ti_encircle.plots.ensemble import ensemble_figures

    t = np.linspace(0.0, 30.0, 301)
    err = np.exp(-t)[None, :, None] * np.ones((4, 1, 3))
    err[:, t > 5.0] = 0.0  # exact zeros: drawn on the floor, which must say so
    res = SimpleNamespace(t=t, target_obs_error=err, leader_obs_error=err, t1_max=37.8, t2_max=75.6,
                          size=4, config=SimpleNamespace(metrics=SimpleNamespace(settle_tol=1e-2)),
                          problem=SimpleNamespace(extra={}), member_settling=lambda which: [1.0] * 4)
    fig = ensemble_figures(res)["ensemble_observer_errors"]
    for ax in fig.axes[:2]:
        assert "m/s" in ax.get_ylabel()
        labels = [ln.get_label() for ln in ax.get_lines()]
        floor = [ln for ln in ax.get_lines() if ln.get_label().startswith("axis floor")]
        assert floor, labels
        assert np.asarray(floor[0].get_ydata())[0] == pytest.approx(ax.get_ylim()[0])


# ------------------------------------------------------------------ sweep figures
def sweep_rows(counts, pinned=None, first_compile=2.2):
    rows = []
    for i, m in enumerate(counts):
        rows.append({
            "status": "ok", "case_index": i, "followers.count": m, "topology.kind": "ring",
            "topology.pinned.evenly_spaced": pinned[i] if pinned else None,
            "settling_time.target_observer": 0.5, "settling_time.leader_observer": 10.0,
            "final_time": 30.0, "n_steps": 30000, "T1_max": 37.8, "T2_max": 75.6, "settle_tol": 1e-2,
            "lambda_min_H": 0.1, "final.distance_error_max": 1e-3,
            "wall_time.compile_s": first_compile if i == 0 else 0.0,
            "wall_time.run_s": 0.01 * m, "wall_time.total_s": 0.01 * m + 0.005 + (3.4 if i == 0 else 0.0)})
    return rows


def test_sweep_axes_are_labelled_in_plain_language():
    from ti_encircle.plots.sweep import sweep_figures

    rows = sweep_rows([500] * 4, pinned=[1, 5, 25, 100])
    fig = sweep_figures(rows, ["topology.pinned.evenly_spaced", "topology.kind"])["sweep_settling"]
    for ax in fig.axes:
        assert "." not in ax.get_xlabel() and "_" not in ax.get_xlabel()
        assert "pinned" in ax.get_xlabel()
    assert "evenly_spaced" not in fig.get_suptitle() if hasattr(fig, "get_suptitle") else True


def test_the_wall_time_figure_leaves_out_the_start_up_and_says_so():
    from ti_encircle.plots.sweep import sweep_figures

    rows = sweep_rows([4, 8, 16, 32])
    ax = sweep_figures(rows, ["followers.count"])["sweep_wall_time"].axes[0]
    ys = np.concatenate([np.asarray(ln.get_ydata(), dtype=float) for ln in ax.get_lines()])
    np.testing.assert_allclose(sorted(set(ys)), [0.04, 0.08, 0.16, 0.32])  # wall_time.run_s
    assert "simulation" in ax.get_ylabel()
    assert any("start-up" in txt.get_text() and "1 case" in txt.get_text() for txt in ax.texts)


# ------------------------------------------------------------------ fits
def test_a_power_law_is_not_fitted_to_fewer_than_five_points():
    with pytest.raises(TooFewPoints, match="at least 5"):
        fit_power_law([0.03, 0.1, 0.3], [0.02, 0.05, 0.12])
    with pytest.raises(TooFewPoints):  # repeats at the same x are not new points
        fit_power_law([0.1] * 4 + [0.3] * 4, np.linspace(1, 2, 8), min_points=2)
    out = power_law_or_table([0.03, 0.1, 0.3], [0.0216, 0.046, 0.124])
    assert out["fit"] is None and "at least 5" in out["reason"]
    assert out["points"][0] == [0.03, 0.0216] and len(out["local_slopes"]) == 2


def test_a_power_law_from_enough_points_has_a_confidence_interval():
    rng = np.random.default_rng(0)
    x = np.geomspace(0.01, 1.0, MIN_POINTS + 3)
    y = 0.3 * x ** 0.75 * np.exp(rng.normal(0.0, 0.05, x.size))
    f = fit_power_law(x, y)
    lo, hi = f.exponent_ci
    assert lo < 0.75 < hi and hi - lo < 0.2 and f.n_points == x.size
    assert f.prefactor_ci[0] < f.prefactor < f.prefactor_ci[1]
    exact = fit_power_law(x, 2.0 * x ** 1.5)
    assert exact.exponent == pytest.approx(1.5) and exact.exponent_ci[1] - exact.exponent_ci[0] < 1e-9
    with pytest.raises(ValueError, match="positive"):
        fit_power_law(x, -y)


def test_the_communication_study_reports_no_power_law_from_its_two_or_three_points():
    fits = json.loads((ROOT / "experiments" / "communication" / "fits.json").read_text())
    for graph in fits.values():
        assert len(graph["sigma_used"]) < MIN_POINTS and graph["fit"] is None and graph["points"]
    text = (ROOT / "experiments" / "communication" / "README.md").read_text()
    assert not re.search(r"σ\^0\.\d", text)  # no "band ≈ 0.29 σ^0.76" claim


# ------------------------------------------------------------------ the studies
STUDIES = sorted(p.name for p in (ROOT / "experiments").iterdir() if p.is_dir())
# folders that hold benchmarks or reruns of another study's data, not a study with figures
NOT_FIGURED = {"bench", "distributed", "plugin_probe"}


@pytest.mark.parametrize("name", [s for s in STUDIES if s not in NOT_FIGURED])
def test_every_study_folder_has_its_figures(name):
    assert list((ROOT / "experiments" / name).rglob("*.png")), f"experiments/{name}/ has no figure"


def test_the_experiments_readme_lists_every_study_with_what_it_found():
    text = (ROOT / "experiments" / "README.md").read_text()
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `([\w/]+?)/?` \| (.+) \|$", text, re.M)}
    for name in STUDIES:
        assert name in rows, f"experiments/README.md does not list {name}/"
    assert "found" in text.lower() or "shows" in text.lower()
    assert "benchmark" not in rows["collisions"].split(";")[0] or "collision" in rows["collisions"]
    assert "avoidance" in rows["collisions"]


def test_the_studies_say_where_they_break_the_scheme_rule_and_where_slots_overlap():
    maneuver = (ROOT / "experiments" / "maneuver" / "README.md").read_text()
    assert "tol / 10" in maneuver or "tol/10" in maneuver
    comm = (ROOT / "experiments" / "communication" / "README.md").read_text()
    assert "tol / 10" in comm or "tol/10" in comm
    scaling = (ROOT / "experiments" / "scaling" / "README.md").read_text()
    assert "two vehicle radii" in scaling and "1.3 cm" in scaling


# ------------------------------------------------------------------ the README's quick start
def test_the_readme_quick_start_figures_come_from_the_quick_start_command():
    import yaml

    readme = (ROOT / "README.md").read_text()
    quick = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    cmd = re.search(r"ti-encircle run (\S+) --out", quick).group(1)
    cfg = yaml.safe_load((ROOT / cmd).read_text())
    images = re.findall(r"!\[[^\]]*\]\((experiments/[^)]+\.png)\)", quick)
    assert images
    for img in images:
        summary = json.loads((ROOT / img).parent.joinpath("summary.json").read_text())
        assert summary["scheme"] == "implicit"  # what scheme: auto picks for configs/paper.yaml
        assert summary["config"]["integration"]["dt"] == pytest.approx(cfg["integration"]["dt"]), img
    nb = json.loads((ROOT / "examples" / "quickstart.ipynb").read_text())
    md = " ".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")
    assert "explicit Euler at dt = 1e-4" not in md
