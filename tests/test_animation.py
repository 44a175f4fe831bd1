"""``ti-encircle animate`` and result.animate(): frames, files, ensembles and bad options."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import ti_encircle
from ti_encircle.plots import animation
from ti_encircle.cli.main import main

SHORT = ["integration.t_final=1.0", "integration.dt=1e-3", "integration.record_interval=10"]
ENSEMBLE = "ensemble={size: 3, seed: 2, perturb: {observer_error: [0.01, 10.0], follower_offset: 0.3}}"


def _frames(path) -> list[np.ndarray]:
    im = Image.open(path)
    out = []
    for k in range(im.n_frames):
        im.seek(k)
        out.append(np.asarray(im.convert("RGB")))
    return out


@pytest.mark.parametrize(("n", "every", "count"), [(101, 1, 101), (101, 10, 11), (101, 7, 16), (5, 10, 2)])
def test_frame_indices(n, every, count):
    idx = animation.frame_indices(n, every)
    assert len(idx) == count and idx[0] == 0 and idx[-1] == n - 1
    assert np.all(np.diff(idx) > 0) and np.all(np.diff(idx)[:-1] == every)


def test_animate_a_run_writes_the_expected_frames(tmp_path, paper_runs, capsys):
    res = paper_runs("paper.yaml", *SHORT)
    res.save(tmp_path / "run", figures=False)
    out = tmp_path / "anim" / "paper.gif"
    assert main(["animate", str(tmp_path / "run"), "--out", str(out), "--every", "10", "--fps", "10",
                 "--trail", "0.5"]) == 0
    assert f"wrote {out}: 11 frames" in capsys.readouterr().out
    frames = _frames(out)
    assert len(frames) == 11 == len(animation.frame_indices(len(res.t), 10))
    assert Image.open(out).info["duration"] == 100
    # the agents move: first and last frames differ, and the drawing is not blank
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum() > 0
    assert (frames[5] < 128).any()
    # default: RUN_DIR/animation.gif
    assert main(["animate", str(tmp_path / "run"), "--every", "50"]) == 0
    assert len(_frames(tmp_path / "run" / "animation.gif")) == 3


def test_animate_an_ensemble_member(tmp_path, configs_dir, capsys):
    res = ti_encircle.simulate(configs_dir / "paper.yaml", [ENSEMBLE, *SHORT])
    res.save(tmp_path, figures=False)
    assert main(["animate", str(tmp_path), "--member", "2", "--every", "25"]) == 0
    gif = tmp_path / "animation_member2.gif"
    assert len(_frames(gif)) == len(animation.frame_indices(len(res.t), 25)) == 5
    # members differ (their followers start displaced differently)
    assert main(["animate", str(tmp_path), "--member", "0", "--every", "25"]) == 0
    a, b = _frames(gif)[0], _frames(tmp_path / "animation_member0.gif")[0]
    assert a.shape != b.shape or np.abs(a.astype(int) - b.astype(int)).sum() > 0  # (sized to each)
    assert main(["animate", str(tmp_path), "--member", "3"]) == 2
    assert "members 0..2" in capsys.readouterr().err


def test_many_agents_and_collision_markers(tmp_path):
    rng = np.random.default_rng(0)
    r, n = 6, 10_001
    agents = np.zeros((r, n, 6))
    agents[:, :, :2] = rng.normal(size=(1, n, 2)) * 10 + np.linspace(0, 1, r)[:, None, None]
    target = np.zeros((r, 6))
    view = animation.RunView(np.linspace(0, 1, r), target, agents, 2.0, 0.6, "10^4 followers")
    out = animation.write_animation(view, tmp_path / "big.gif", every=1, collision_radius=0.05)
    assert len(_frames(out)) == r


@pytest.mark.parametrize(("args", "needle"), [
    (["--out", "x.avi"], "must end in .gif or .mp4"),
    (["--fps", "0"], "--fps 0"),
    (["--every", "0"], "--every 0"),
    (["--trail", "-1"], "--trail -1"),
])
def test_bad_options_exit_2_before_loading(tmp_path, args, needle, capsys):
    assert main(["animate", str(tmp_path / "not-there"), *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_mp4_without_ffmpeg_says_so(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(animation.shutil, "which", lambda name: None)
    assert main(["animate", str(tmp_path), "--out", str(tmp_path / "a.mp4")]) == 2
    assert "needs ffmpeg, which is not installed" in capsys.readouterr().err


def test_html_animation_for_notebooks(paper_runs):
    res = paper_runs("paper.yaml", *SHORT)
    anim = res.animate(every=25)
    assert anim.n_frames == 5
    html = anim._repr_html_()
    assert "<script" in html and html.count("data:image/png;base64") == 5
