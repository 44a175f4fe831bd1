"""The result side of the feature registry (issue #25, item 1): a feature's ``summary.json``
entries, printed lines and figures reach a run through :class:`~ti_encircle.features.base.Feature`'s
hooks, and ``results/``, ``plots/`` and ``cli/`` name no feature's report or figures.

The byte-for-byte sameness of the files is checked by the results-io, CLI, figure and feature
tests; here: the orders, the refusal of a bad place, and a stand-in feature registered for one
test, whose block, line and figure appear where the hooks say.
"""

import ast
from pathlib import Path

import pytest
import yaml

from ti_encircle.features import registry
from ti_encircle.features.base import REPORT_PLACES, Feature
from ti_encircle.features.communication.feature import Communication
from ti_encircle.features.proximity.feature import Proximity

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "ti_encircle"


def _imported(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


@pytest.mark.parametrize("folder", ["results", "plots", "cli"])
def test_results_plots_and_cli_name_no_features_report_or_figures(folder):
    bad = []
    for path in sorted((PKG / folder).glob("*.py")):
        for mod in _imported(path):
            parts = mod.split(".")
            if "features" in parts and parts[-1] in ("report", "figures"):
                bad.append(f"{path.relative_to(ROOT)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_the_orders_keep_the_files_as_they_were():
    # summary.json: collisions before communication; printed: communication before the
    # settling diagnosis, collisions after it
    order = registry.summary_order()
    assert set(order) == set(registry.FEATURES)
    assert order.index(Proximity) < order.index(Communication)
    assert Communication in registry.report_order("conditions")
    assert registry.report_order("outcomes") == (Proximity,)
    assert all(f.report_place in REPORT_PLACES for f in registry.FEATURES)


def test_a_bad_report_place_is_refused(monkeypatch):
    class Odd(Feature):
        name = "odd"
        report_place = "margins"

    monkeypatch.setattr(registry, "FEATURES", registry.FEATURES + (Odd,))
    with pytest.raises(ValueError, match="odd: report_place is none of conditions, outcomes"):
        registry.report_order("conditions")
    with pytest.raises(ValueError, match="no report place 'middle'"):
        registry.report_order("middle")


def test_the_run_files_hold_every_features_figure():
    from ti_encircle.results.run_output import run_files

    files = run_files()
    for n in ("slot_angles", "target_observer_components", "leader_observer_components",
              "collisions_over_time"):
        assert f"{n}.png" in files
    assert registry.figure_names() == ("target_observer_components", "leader_observer_components",
                                       "collisions_over_time", "slot_angles")


def test_a_features_hooks_without_anything_to_report_are_empty():
    for f in registry.FEATURES:
        assert f.report_lines({}) == [] and f.ensemble_report_lines({}) == []


class _Marker(Feature):
    """A stand-in feature with every result hook, on whenever registered."""

    name = "marker"
    summary_rank = 5
    report_place = "outcomes"
    figure_names = ("marker_figure",)

    @classmethod
    def in_config(cls, cfg):
        return True

    @classmethod
    def summary(cls, result):
        return {"marker": {"samples": len(result.t)}}

    @classmethod
    def report_lines(cls, summary):
        return [f"  marker: {summary['marker']['samples']} samples"]

    @classmethod
    def config_warnings(cls, cfg):
        return ["marker: a warning from the configuration"]

    @classmethod
    def figures(cls, result, columns=2):
        from matplotlib.figure import Figure

        def draw():
            fig = Figure()
            fig.subplots().plot(result.t, result.t)
            return fig

        return {"marker_figure": draw}


def test_a_registered_feature_reaches_the_summary_the_printed_report_and_the_figures(
        monkeypatch):
    from ti_encircle import simulate
    from ti_encircle.cli.main import format_summary
    from ti_encircle.config import validate_config

    monkeypatch.setattr(registry, "FEATURES", registry.FEATURES + (_Marker,))
    raw = yaml.safe_load((ROOT / "configs" / "paper.yaml").read_text())
    raw["integration"].update(backend="numpy", scheme="explicit", t_final=0.02, dt=1e-3,
                              record_interval=5)
    raw["output"]["observer_components"] = False
    res = simulate(validate_config(raw))
    s = res.summary
    keys = list(s)
    assert s["marker"] == {"samples": len(res.t)} and keys.index("marker") < keys.index("n_steps")
    assert "marker" in s["features"]
    assert "marker: a warning from the configuration" in s["warnings"]
    lines = format_summary(s).splitlines()
    at = lines.index(f"  marker: {len(res.t)} samples")
    assert lines[at + 1].startswith("  WARNING: ") and lines[-1].startswith("  wall time")
    figs = res.plot()
    assert list(figs)[4:] == ["marker_figure"]
