"""Every shipped example ends in an encirclement: both observers settled and the followers on the
ring (the formation settled), unless its file says it demonstrates a failure.

Covers configs/*.yaml but the feature examples (tests/helpers.FEATURE_CONFIGS, about a minute
each: tests/test_configs_examples.py runs them in the slow tier), every experiment file
(experiments/*.yaml, experiments/*/*.yaml; each shortened to a few of its cases, at most 64 followers, first seed only) and the examples of the
--help texts. A run counts as encircled when ``settling_time`` of the target observer, the leader
observer and the formation are all set (each then held for ``metrics.min_dwell`` before t_final)
and the final distance error is within ``metrics.formation_distance_tol``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config

from helpers import FEATURE_CONFIGS

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = [p for p in sorted((ROOT / "configs").glob("*.yaml")) if p.name not in FEATURE_CONFIGS]
EXPERIMENTS = sorted((ROOT / "experiments").glob("*.yaml")) + sorted((ROOT / "experiments").glob("*/*.yaml"))
#: the most followers a shortened experiment case runs with
MAX_M = 64
FAILURE_NOTE = "demonstrates a failure"


def assert_encircled(res, where: str) -> None:
    s = res.summary
    st = s["settling_time"]
    assert st["target_observer"] is not None, f"{where}: {s['unsettled']}"
    assert st["leader_observer"] is not None, f"{where}: {s['unsettled']}"
    assert st["formation"] is not None, f"{where}: {s['unsettled']}"
    assert s["unsettled"] is None, where
    assert s["final"]["distance_error_max"] <= res.config.metrics.formation_distance_tol, where


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_shipped_config_ends_encircled(path):
    assert FAILURE_NOTE not in path.read_text()
    res = simulate(path)
    assert_encircled(res, path.name)
    # the paper's law has no collision avoidance: a close approach of point agents is said, and
    # is the only warning a shipped example may have
    others = [w for w in res.summary["warnings"] if "came within" not in w]
    assert not others, others


def _short_cases(path: Path):
    """A few cases of an experiment file: one per distinct topology (the smallest M, first seed),
    with M capped at MAX_M (and a pinning count capped to fit)."""
    from ti_encircle.studies.sweep import build_cases, load_experiment

    cases = build_cases(load_experiment(path), path)
    picked: dict[str, object] = {}
    for c in sorted(cases, key=lambda c: (c.config.followers.count, c.index)):
        cfg = c.config
        key = (cfg.topology.kind, cfg.integration.scheme, cfg.integration.dt)
        if key not in picked:
            picked[key] = c
    out = []
    for c in list(picked.values())[:4]:
        d = c.config.to_dict()
        if d["followers"]["count"] > MAX_M:
            d["followers"]["count"] = MAX_M
            pin = d["topology"]["pinned"]
            if isinstance(pin, dict):
                d["topology"]["pinned"] = {k: (min(v, 8) if isinstance(v, int) else v)
                                           for k, v in pin.items()}
            d["topology"]["params"] = {k: v for k, v in d["topology"].get("params", {}).items()
                                       if k == "seed"}  # generator defaults for the new M
        out.append((c.label, load_config(d)))
    return out


@pytest.mark.parametrize("path", EXPERIMENTS, ids=lambda p: str(p.relative_to(ROOT / "experiments")))
def test_experiment_examples_end_encircled(path):
    demonstrates_failure = FAILURE_NOTE in path.read_text()
    cases = _short_cases(path)
    assert cases
    for label, cfg in cases:
        res = simulate(cfg)
        where = f"{path.name} {label}"
        if demonstrates_failure and res.summary["scheme"] == "explicit":
            # the failure it demonstrates: explicit Euler's band, said in the run's own words
            assert res.summary["unsettled"] is not None and res.summary["warnings"], where
            assert "chattering band" in res.summary["unsettled"], where
        else:
            assert_encircled(res, where)


def test_compare_help_example_settles_every_graph_and_ranks_complete_above_ring():
    """The example of ``ti-encircle compare --help`` (one seed instead of three)."""
    from ti_encircle.studies import compare
    from ti_encircle.cli import compare as compare_args

    assert "--followers 32 --topologies ring,complete,watts_strogatz" in compare_args.defaults_text()
    specs = compare.parse_topologies("ring,complete,watts_strogatz")
    result = compare.run_compare(compare.build_runs(None, specs, 32, None, 1, []))
    rows = {r["topology"]: r for r in result.table}
    for label, row in rows.items():
        for key in ("settling_time.target_observer", "settling_time.leader_observer", "settling_time.formation"):
            assert row[key]["median"] is not None, (label, key)
    ring, complete = rows["ring"], rows["complete"]
    assert complete["rank"] < ring["rank"]
    # a clear margin in the target observer's settling time
    assert complete["settling_time.target_observer"]["median"] * 2 < ring["settling_time.target_observer"]["median"]
    assert result.setup["scheme"] == "implicit"


def test_the_200_follower_paper_command_settles():
    """``ti-encircle run configs/paper.yaml --set followers.count=200 --set
    topology.kind=random_geometric --set followers.p0=null --set 'followers.init={distribution:
    uniform_disk, radius: 20, seed: 1}'`` with nothing else changed."""
    res = simulate(ROOT / "configs" / "paper.yaml", overrides=[
        "followers.count=200", "topology.kind=random_geometric", "followers.p0=null",
        "followers.init={distribution: uniform_disk, radius: 20, seed: 1}"])
    s = res.summary
    assert s["scheme"] == "implicit" and s["scheme_choice"]["requested"] == "auto"
    assert s["settling_time"]["target_observer"] is not None
    assert s["settling_time"]["leader_observer"] is not None
    assert s["final"]["distance_error_max"] < 0.05


def test_the_notebook_uses_the_python_api_not_the_command_line():
    """examples/quickstart.ipynb studies through ti_encircle.sweep/compare (it runs end to end in
    tests/test_notebook.py, with the notebook extra)."""
    import json

    nb = json.loads((ROOT / "examples" / "quickstart.ipynb").read_text())
    code = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    assert "ti_encircle.cli" not in code and "from ti_encircle.studies.compare" not in code
    assert "ti_encircle.sweep(" in code and "ti_encircle.compare(" in code
