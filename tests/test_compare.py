"""``ti-encircle compare``: parsing, errors, the ranking λmin(H) implies, and the files written."""

from __future__ import annotations

import csv
import json
import math

import pytest
import yaml

from ti_encircle.studies import compare
from ti_encircle.cli import compare as compare_args
from ti_encircle.cli.main import main
from ti_encircle.errors import ConfigError, SimulationError

# Short, chattering-free runs (the implicit scheme). Uniform observer gains and observers started
# with a random error of 5 m (so the followers disagree and the graph matters), and a leader
# observer gain kappa that dominates the leader's input r*u0 (~11, docs/model.md), so that (16)
# settles within the 3 s on every graph.
SHORT = ["--set", "integration.scheme=implicit", "--set", "integration.dt=1e-3",
         "--set", "integration.t_final=3", "--set", "integration.record_interval=10"]
GRAPH_MATTERS = ["--set", "observers.init={error: 5, seed: 0}",
                 "--set", "observers.target.alpha=1", "--set", "observers.target.beta=1",
                 "--set", "observers.leader.gamma=1", "--set", "observers.leader.kappa=20"]


# ----------------------------------------------------------------------------- parsing
def test_parse_names_and_per_topology_params():
    specs = compare.parse_topologies("ring, watts_strogatz:k=6,p=0.2,star,random_geometric:radius=0.4")
    assert [s.kind for s in specs] == ["ring", "watts_strogatz", "star", "random_geometric"]
    assert specs[0].params == () and specs[2].params == ()
    ws = specs[1].param_dict
    assert ws == {"k": 6, "p": 0.2} and isinstance(ws["k"], int) and isinstance(ws["p"], float)
    assert specs[1].label == "watts_strogatz:k=6,p=0.2"
    assert specs[3].param_dict == {"radius": 0.4}
    # a repeated option adds entries; the default list is the eight generators
    assert [s.kind for s in compare.parse_topologies(["ring", "grid:rows=2"])] == ["ring", "grid"]
    assert [s.kind for s in compare.parse_topologies(",".join(compare.DEFAULT_TOPOLOGIES))] == list(
        compare.DEFAULT_TOPOLOGIES)


@pytest.mark.parametrize("text, needle", [
    ("k=6,ring", "comes before any topology"),
    ("watts_strogatz:k", "bad parameter"),
    ("watts_strogatz:k=4,k=6", "given twice"),
    ("ring,ring", "listed twice"),
    ("", "no topology given"),
])
def test_parse_topologies_malformed(text, needle):
    with pytest.raises(ConfigError, match=needle):
        compare.parse_topologies(text)


def test_parse_pinned_rules_and_lists():
    assert compare.parse_pinned("first:1") == {"first": 1}
    assert compare.parse_pinned("evenly_spaced:3") == {"evenly_spaced": 3}
    assert compare.parse_pinned("highest_degree:2") == {"highest_degree": 2}
    assert compare.parse_pinned("1,5,9") == [1, 5, 9]
    assert compare.parse_pinned("4") == [4]
    for bad in ("most:2", "first:x", "1,a", ","):
        with pytest.raises(ConfigError, match="--pinned"):
            compare.parse_pinned(bad)


def test_default_base_is_the_paper_scenario_with_the_documented_changes(configs_dir):
    """compare's default scenario: configs/paper.yaml with compare.BASE_CHANGES (followers in a
    seeded box, observers off the truth, uniform gains with kappa above the leader's input, the
    studies' step and horizon), each of which its --help names."""
    paper = yaml.safe_load((configs_dir / "paper.yaml").read_text())
    base = compare.paper_base()
    changed = {key.split(".")[0] for key in compare.BASE_CHANGES}
    for section in paper:
        if section not in changed | {"output"}:
            assert base[section] == paper[section], section
    expect = {k: v for k, v in paper["followers"].items() if k != "p0"}
    assert {k: v for k, v in base["followers"].items() if k != "init"} == expect
    for key, value in compare.BASE_CHANGES.items():
        section, leaf = key.split(".")
        assert base[section][leaf] == value, key
    assert {k: v for k, v in base["integration"].items() if k not in ("dt", "t_final", "record_interval")} \
        == {k: v for k, v in paper["integration"].items() if k not in ("dt", "t_final", "record_interval")}
    assert base["observers"]["init"]["error"] > 0  # off the truth: the graph has work to do
    assert base["observers"]["leader"]["kappa"] > 12.3  # above the leader's largest r|u_0|
    text = compare_args.defaults_text()
    assert "default scenario" in text and "error: 5, seed: 0" in text and "kappa = 20" in text


def test_seeds_redraw_graph_and_initial_states():
    runs = compare.build_runs(
        {**compare.paper_base(), "observers": {"init": {"error": 1.0, "seed": 4}}},
        compare.parse_topologies("ring,random_geometric:radius=0.9,seed=10"),
        n_followers=6, pinned={"evenly_spaced": 2}, n_seeds=3)
    assert [(r.spec.kind, r.seed_index) for r in runs] == [
        ("ring", 0), ("ring", 1), ("ring", 2),
        ("random_geometric", 0), ("random_geometric", 1), ("random_geometric", 2)]
    assert [r.config.topology.params.get("seed") for r in runs] == [None] * 3 + [10, 11, 12]
    assert [r.config.followers.init.seed for r in runs] == [0, 1, 2] * 2
    assert [r.config.observers.init.seed for r in runs] == [4, 5, 6] * 2
    assert all(r.config.followers.count == 6 for r in runs)
    assert all(r.config.to_dict()["topology"]["pinned"] == {"evenly_spaced": 2} for r in runs)
    # --set moves the first seed, even by setting a whole section, but the seeds are still redrawn
    runs = compare.build_runs(None, compare.parse_topologies("ring"), n_followers=4, n_seeds=2,
                              sets=["observers.init={error: 2, seed: 7}", "followers.init.seed=3"])
    assert [r.config.observers.init.seed for r in runs] == [7, 8]
    assert [r.config.followers.init.seed for r in runs] == [3, 4]


# ----------------------------------------------------------------------------- errors
def test_unknown_topology_exit_2_lists_valid_names(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["compare", "--topologies", "ring,hypercube", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "unknown topology 'hypercube'" in err and "Traceback" not in err
    for kind in compare.DEFAULT_TOPOLOGIES:
        assert kind in err
    assert not out.exists()


@pytest.mark.parametrize("spec, needle", [
    ("watts_strogatz:k=3", "topology.params.k: watts_strogatz needs an even k"),
    ("watts_strogatz:q=1", "topology.params.q: unknown parameter for kind 'watts_strogatz'"),
    ("random_geometric:radius=abc", "topology.params.radius: expected a number"),
    ("ring:k=2", "unknown parameter for kind 'ring'"),
    ("barabasi_albert:m=9", "topology.params.m: barabasi_albert needs 1 <= m < M"),
])
def test_bad_params_exit_2_with_the_configs_message(tmp_path, capsys, spec, needle):
    out = tmp_path / "o"
    assert main(["compare", "--followers", "6", "--topologies", f"ring,{spec}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and spec in err and "Traceback" not in err
    assert not out.exists()


def test_other_bad_input_exit_2(tmp_path, capsys):
    out = str(tmp_path / "o")
    assert main(["compare", "--followers", "6", "--pinned", "first:9", "--out", out]) == 2
    assert "topology.pinned.first" in capsys.readouterr().err
    assert main(["compare", "--set", "topology.kind=star", "--out", out]) == 2
    assert "use --topologies" in capsys.readouterr().err
    assert main(["compare", "--base", str(tmp_path / "missing.yaml"), "--out", out]) == 2
    assert "file not found" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_base_file_with_other_follower_count(tmp_path, configs_dir):
    out = tmp_path / "b"
    assert main(["compare", "--base", str(configs_dir / "paper_line.yaml"), "--followers", "5",
                 "--topologies", "star", "--out", str(out), "--no-figures", "--quiet", *SHORT,
                 "--set", "integration.t_final=0.1"]) == 0
    cfg = json.loads((out / "compare.json").read_text())["config"]
    assert cfg["followers"]["count"] == 5 and "p0" not in cfg["followers"]
    assert cfg["followers"]["init"]["distribution"] == "uniform_box"
    assert cfg["topology"]["kind"] == "star" and cfg["topology"]["pinned"] == [1]


def test_nothing_written_when_a_run_fails(tmp_path, monkeypatch, capsys):
    import ti_encircle.simulation as simulation

    real, calls = simulation.simulate, []

    def second_fails(cfg, *a, **k):
        calls.append(cfg.topology.kind)
        if len(calls) == 2:
            raise SimulationError("non-finite state at t = 0.1 s (injected)")
        return real(cfg, *a, **k)

    monkeypatch.setattr(simulation, "simulate", second_fails)
    out = tmp_path / "o"
    assert main(["compare", "--followers", "4", "--topologies", "ring,path", "--out", str(out),
                 "--quiet", *SHORT, "--set", "integration.t_final=0.1"]) == 2
    err = capsys.readouterr().err
    assert "path: non-finite state" in err
    assert not out.exists()


# ----------------------------------------------------------------------------- a real comparison
@pytest.fixture(scope="module")
def six_followers(tmp_path_factory):
    """path and complete on M = 6 (implicit, 3 s), run once through the command line."""
    out = tmp_path_factory.mktemp("compare") / "out"
    import io
    from contextlib import redirect_stdout

    buf = io.StringIO()
    with redirect_stdout(buf):
        code = main(["compare", "--followers", "6", "--topologies", "path,complete", "--pinned", "1",
                     "--out", str(out), "--quiet", *SHORT, *GRAPH_MATTERS])
    assert code == 0
    return out, buf.getvalue()


def test_complete_ranks_above_path(six_followers):
    out, printed = six_followers
    report = json.loads((out / "compare.json").read_text())
    assert report["order"] == ["complete", "path"]
    rows = {r["topology"]: r for r in report["table"]}
    c, p = rows["complete"], rows["path"]
    # λmin(H) of the pinned complete graph exceeds the pinned path's, so its bounds are shorter ...
    assert c["lambda_min_H"]["median"] > p["lambda_min_H"]["median"]
    assert c["T2_max"]["median"] < p["T2_max"]["median"]
    # ... and the measured leader observer (the table's key) settles sooner
    tc, tp = c["settling_time.leader_observer"]["median"], p["settling_time.leader_observer"]["median"]
    assert tc is not None and tp is not None and tc < tp
    assert (c["rank"], p["rank"]) == (1, 2)
    assert c["topology.n_edges"]["median"] == 15 and c["topology.max_degree"]["median"] == 5 \
        and c["topology.diameter"]["median"] == 1
    assert p["topology.n_edges"]["median"] == 5 and p["topology.diameter"]["median"] == 5
    table_lines = [ln for ln in printed.splitlines() if ln.split()[:1] in (["1"], ["2"])]
    assert [ln.split()[1] for ln in table_lines] == ["complete", "path"]
    assert "settle(16)" in printed and "lmin(H)" in printed


def test_files_written(six_followers):
    out, printed = six_followers
    assert sorted(p.name for p in out.iterdir()) == [
        "compare.csv", "compare.json", "compare_observer_errors.png", "compare_settling.png"]
    for png in ("compare_observer_errors.png", "compare_settling.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and (out / png).stat().st_size > 5000
    with open(out / "compare.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["topology"] for r in rows] == ["complete", "path"]
    assert set(compare.CSV_COLUMNS) == set(rows[0])
    # K6 with one follower pinned: lambda_min(H) = (7 - sqrt(45)) / 2, written with full precision
    assert math.isclose(float(rows[0]["lambda_min_H"]), (7 - math.sqrt(45)) / 2, rel_tol=1e-12)
    report = json.loads((out / "compare.json").read_text())
    assert report["n_followers"] == 6 and report["n_seeds"] == 1 and report["scheme"] == "implicit"
    assert len(report["runs"]) == 2 and report["config"]["integration"]["t_final"] == 3
    assert f"wrote {out}/" in printed


def test_seeds_give_median_and_spread(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["compare", "--followers", "6", "--topologies", "ring,random_geometric:radius=0.8",
                 "--seeds", "2", "--out", str(out), "--no-figures", "--quiet", *SHORT,
                 "--set", "integration.t_final=0.2"]) == 0
    printed = capsys.readouterr().out
    assert "2 seeds: median [min-max]" in printed
    report = json.loads((out / "compare.json").read_text())
    rg = next(r for r in report["table"] if r["kind"] == "random_geometric")
    assert rg["n_seeds"] == 2 and set(rg["topology.n_edges"]) == {"median", "min", "max"}
    assert rg["topology.n_edges"]["min"] <= rg["topology.n_edges"]["median"] <= rg["topology.n_edges"]["max"]
    with open(out / "compare.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 4
    seeds = sorted(r["params"] for r in rows if r["kind"] == "random_geometric")
    assert seeds == ["radius=0.8;seed=0", "radius=0.8;seed=1"]
    assert not (out / "compare_settling.png").exists()
