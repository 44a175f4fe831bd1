"""Errors and messages that show the way: a p0 list of the wrong length says how to get a seeded
layout instead; ``validate`` on an experiment file says it is one and validates its cases."""

from __future__ import annotations

from pathlib import Path

import pytest

from ti_encircle.cli.main import main
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent


def test_p0_of_the_wrong_length_points_to_a_seeded_layout(configs_dir):
    with pytest.raises(ConfigError) as exc:
        load_config(configs_dir / "paper.yaml", ["followers.count=200"])
    msg = str(exc.value)
    assert "followers.p0: 4 positions given for followers.count = 200" in msg
    assert "followers.p0=null plus followers.init" in msg and "uniform_disk" in msg
    # ... and the way it shows works
    cfg = load_config(configs_dir / "paper.yaml", [
        "followers.count=200", "followers.p0=null",
        "followers.init={distribution: uniform_disk, radius: 20, seed: 1}"])
    assert cfg.followers.count == 200


def test_validate_on_an_experiment_validates_its_cases(capsys, tmp_path):
    exp = ROOT / "experiments" / "scaling_small.yaml"
    assert main(["validate", str(exp)]) == 0
    out = capsys.readouterr().out
    assert "an experiment file" in out and "all 8 cases valid" in out and "ti-encircle sweep" in out
    bad = tmp_path / "bad.yaml"
    text = exp.read_text().replace("../configs/paper.yaml", str(ROOT / "configs" / "paper.yaml"))
    bad.write_text(text.replace("followers.count: [4, 8, 16, 32]", "followers.count: [4, 0]"))
    assert main(["validate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "followers.count" in err and "case" in err and "Traceback" not in err
    assert main(["validate", str(exp), "--set", "integration.t_final=5"]) == 0  # every case
    assert "all 8 cases valid" in capsys.readouterr().out
    assert main(["validate", str(exp), "--set", "followers.count=3"]) == 2  # a swept key
    assert "the experiment sweeps" in capsys.readouterr().err


def test_validate_says_which_scheme_auto_picks(configs_dir, capsys):
    assert main(["validate", str(configs_dir / "paper.yaml")]) == 0
    out = capsys.readouterr().out
    assert ("scheme: continuous-time limit (implicit, dt = 0.001 s) (auto: explicit Euler's "
            "estimated chattering band") in out
