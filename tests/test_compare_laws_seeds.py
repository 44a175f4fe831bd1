"""``compare --laws ... --seeds K`` (issue 30): the intervals (median by binomial order
statistics, success rate by Wilson), the seeded members (the same seeds for every law, as
``compare --seeds`` redraws them), bad K, and one tiny run: the table, the files."""

from __future__ import annotations

import csv
import json
import math

import pytest

from ti_encircle.cli.main import main
from ti_encircle.errors import ConfigError
from ti_encircle.cli.compare import parse_topologies
from ti_encircle.studies import compare_laws, compare_laws_seeds as cls
from ti_encircle.studies.cases import case_key
from ti_encircle.studies.intervals import median_interval, separate, wilson_interval

TINY = ["--set", "integration.t_final=0.2", "--set", "integration.record_interval=10"]


def _coverage(n: int, j: int) -> float:  # P(x_(j) <= median <= x_(n-j+1)), counted directly
    return sum(math.comb(n, i) for i in range(j, n - j + 1)) / 2 ** n


def test_median_interval_is_the_binomial_order_statistic_one():
    iv = median_interval(list(range(50, 0, -1)))  # 1..50, unsorted
    assert (iv["median"], iv["lo"], iv["hi"], iv["n"]) == (25.5, 18, 33, 50)
    assert iv["coverage"] == pytest.approx(_coverage(50, 18)) and iv["coverage"] >= 0.95
    assert _coverage(50, 19) < 0.95  # the narrowest that reaches 95 %
    small = median_interval([3.0, 1.0, 2.0])  # no pair reaches 95 %: [min, max], its coverage
    assert (small["lo"], small["hi"], small["coverage"]) == (1.0, 3.0, 0.75)
    # never (None) is the largest value: the median and the upper end may be never
    nv = median_interval([1.0, None, None, 2.0, None])
    assert nv["median"] is None and nv["lo"] == 1.0 and nv["hi"] is None
    assert median_interval([1.0, float("nan")])["median"] is None


def test_wilson_interval_and_separation():
    w = wilson_interval(5, 10)
    assert (round(w["lo"], 4), round(w["hi"], 4), w["rate"]) == (0.2366, 0.7634, 0.5)
    z = wilson_interval(0, 3)
    assert z["lo"] == 0.0 and round(z["hi"], 4) == 0.5615
    assert separate({"lo": 1, "hi": 2}, {"lo": 3, "hi": 4}) is True
    assert separate({"lo": 1, "hi": 3}, {"lo": 2, "hi": None}) is False
    assert separate({"lo": 1, "hi": 2}, {"lo": None, "hi": None}) is True  # all never
    assert separate({"lo": None, "hi": None}, {"lo": None, "hi": None}) is False
    assert separate({"lo": 1, "hi": 2}, median_interval([float("nan")])) is None  # missing
    assert separate({"lo": 1, "hi": 2}, {"lo": 5, "hi": None}, never=False) is None


def test_members_share_the_seeds_and_equal_their_single_run():
    runs, scheme, meta = cls.build_law_seed_runs(None, ["song2022", "linear"], 3,
                                                 sets=["integration.t_final=0.2"])
    assert scheme == "explicit" and meta["start_replaced"] is True
    assert meta["redrawn"] == {"followers.init.seed": 0}
    assert [(r.law, r.seed) for r in runs] == [("song2022", 0), ("song2022", 1), ("song2022", 2),
                                             ("linear", 0), ("linear", 1), ("linear", 2)]
    for r in runs:  # the same start for every law at one seed index
        assert r.config.followers.init.seed == r.seed and r.config.followers.p0 is None
    # member (linear, 2) is the single compare --laws run with that seed
    one, _ = compare_laws.build_law_runs(None, ["linear"], sets=[
        "integration.t_final=0.2", "integration.scheme=explicit", "followers.p0=null",
        "followers.init={distribution: uniform_box, seed: 2}"])
    assert case_key(one[0].config) == case_key(runs[5].config)


def test_a_random_graph_and_the_observers_start_are_redrawn():
    runs, _, meta = cls.build_law_seed_runs(
        None, ["linear"], 2, n_followers=6,
        topology=parse_topologies("watts_strogatz:k=2,seed=4")[0],
        sets=["observers.init={error: 1, seed: 7}"])
    assert meta["redrawn"] == {"topology.params.seed": 4, "followers.init.seed": 0,
                               "observers.init.seed": 7}
    assert [r.config.topology.params["seed"] for r in runs] == [4, 5]
    assert [r.config.observers.init.seed for r in runs] == [7, 8]


def test_every_seeded_draw_is_redrawn_per_seed():
    from ti_encircle.features.plant_mismatch.spec import spec_from_config

    runs, _, meta = cls.build_law_seed_runs(
        None, ["song2022"], 2, sets=["integration.t_final=0.2",
                                     "vehicle={r: {distribution: uniform, spread: 0.2, seed: 3}}"])
    assert meta["redrawn"]["vehicle.r.seed"] == 3
    assert [r.config.vehicle.r.seed for r in runs] == [3, 4]
    r0, r1 = (spec_from_config(r.config).array() for r in runs)
    assert r0.shape == r1.shape and not (r0 == r1).any()  # another fleet
    runs, _, meta = cls.build_law_seed_runs(
        None, ["linear"], 2, sets=["integration.t_final=0.2",
                                   "vehicle={state_noise: {std: 0.01, seed: 5}}"])
    assert [r.config.vehicle.state_noise.seed for r in runs] == [5, 6]
    _, _, meta = cls.build_law_seed_runs(
        None, ["song2022"], 2, sets=["integration.t_final=0.2", "integration.scheme=explicit",
                                     "disturbance={kind: random, bound: 0.1, seed: 2}",
                                     "communication={noise: {std: 0.01, seed: 4}, loss: "
                                     "{model: bernoulli, p: 0.1, seed: 6}}"])
    assert {k: meta["redrawn"][k] for k in ("disturbance.seed", "communication.noise.seed",
                                            "communication.loss.seed")} == {
        "disturbance.seed": 2, "communication.noise.seed": 4, "communication.loss.seed": 6}


@pytest.mark.parametrize("k", ["0", "-3", "10001"])
def test_bad_k_exits_2_and_writes_nothing(tmp_path, capsys, k):
    out = tmp_path / "c"
    assert main(["compare", "--laws", "song2022,linear", "--seeds", k, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--seeds: give a whole number of seeds from 2 to 10,000" in err
    assert "Traceback" not in err and not out.exists()
    with pytest.raises(ConfigError, match="--seeds"):
        cls.build_law_seed_runs(None, ["linear"], 1)


def test_three_seeds_rows_intervals_and_files(tmp_path, capsys):
    out = tmp_path / "laws"
    rc = main(["compare", "--laws", "linear,song2022", "--seeds", "3", "--out", str(out),
               "--quiet", "--no-figures", *TINY])  # the figure: test_the_python_api_with_seeds
    assert rc == 0
    printed = capsys.readouterr().out
    assert "3 seeds (redrawn: followers.init.seed" in printed and "coverage 75.0 %" in printed
    assert "intervals (< : separate" in printed and "peak |u|: " in printed
    assert sorted(p.name for p in out.iterdir()) == sorted(cls.LAW_SEED_FILES[:-1])
    members = list(csv.DictReader((out / "compare_laws.csv").open()))
    assert [(m["law"], m["seed"]) for m in members] == [
        ("linear", "0"), ("linear", "1"), ("linear", "2"),
        ("song2022", "0"), ("song2022", "1"), ("song2022", "2")]
    report = json.loads((out / "compare_laws.json").read_text())
    assert report["n_seeds"] == 3 and report["interval_median"].startswith("binomial")
    for row in report["table"]:
        peaks = sorted(m["control.peak_u_norm"] for m in report["rows"] if m["law"] == row["law"])
        iv = row["control.peak_u_norm"]
        assert (iv["lo"], iv["median"], iv["hi"]) == (peaks[0], peaks[1], peaks[2])
        assert row["control.success"]["successes"] == 0  # 0.2 s: nothing settles
    intervals = list(csv.DictReader((out / "compare_laws_intervals.csv").open()))
    assert [r["law"] for r in intervals] == ["linear", "song2022"]
    seps = {(s["metric"], s["a"], s["b"]): s for s in report["separations"]}
    s = seps[("control.peak_u_norm", "linear", "song2022")]
    lin, song = (r["control.peak_u_norm"] for r in report["table"])
    assert s["separate"] == (lin["hi"] < song["lo"] or song["hi"] < lin["lo"])


def test_the_python_api_with_seeds(tmp_path):
    from ti_encircle.studies.api import compare_laws as api_compare_laws

    res = api_compare_laws("linear", overrides={"integration.t_final": 0.2}, seeds=2,
                           out=tmp_path / "api")
    assert sorted(p.name for p in (tmp_path / "api").iterdir()) == sorted(cls.LAW_SEED_FILES)
    assert [(r.law, r.seed) for r in res.runs] == [("linear", 0), ("linear", 1)]
    assert res.table[0]["n_seeds"] == 2 and "intervals (" not in res.table_text  # one law
    fig = res.plot()["compare_laws"]
    assert [a.get_title() for a in fig.axes if a.get_visible()] == [h for _, h in res.shown]
