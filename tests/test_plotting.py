"""Tests of ti_encircle.plots.run: figures build without pyplot and PNGs are written."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

from ti_encircle.plots import run as plotting
from ti_encircle.results.metrics import formation_errors, slot_angles
from ti_encircle.plots.run import (
    plot_formation_errors,
    plot_observer_errors,
    plot_trajectories,
    save_figures,
)

L = 2.0
THETA0 = math.pi / 5
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def spiral_run(n_agents, n_samples=60, seed=0):
    """Agents that spiral from random starts onto their slots about a drifting target."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 10.0, n_samples)
    target = np.zeros((n_samples, 6))
    target[:, 0] = 0.5 * t
    target[:, 1] = 0.2 * t
    target[:, 2:4] = [0.5, 0.2]
    start = rng.uniform(-5, 5, size=(n_agents, 2))
    ang = slot_angles(THETA0, n_agents)
    slot = np.stack([L * np.cos(ang), L * np.sin(ang)], axis=-1)
    w = np.exp(-0.5 * t)[:, None, None]
    agents = np.zeros((n_samples, n_agents, 6))
    agents[..., 0:2] = target[:, None, 0:2] + w * start[None] + (1 - w) * slot[None]
    agents[..., 2:4] = target[:, None, 2:4]
    return t, target, agents


def obs_errors(t, n_followers, seed=0):
    rng = np.random.default_rng(seed)
    rates = rng.uniform(1.0, 5.0, size=n_followers)
    err = 10.0 * np.exp(-rates[None, :] * t[:, None])
    err[t > 3.0] = 0.0  # exact zeros must not break the log axis
    return err


def assert_png(path, min_bytes=5_000):
    assert path.exists()
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > min_bytes


def test_import_does_not_pull_in_pyplot():
    # the module builds Figure objects directly; pyplot (and its backend choice) stays untouched
    code = ("import sys, ti_encircle.plots.run as p, numpy as np; "
            "f = p.plot_observer_errors(np.arange(3.0), np.ones((3, 2)), 'x'); "
            "print('matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    assert out.stdout.strip() == "False"


def test_plot_trajectories_small(tmp_path):
    _, target, agents = spiral_run(5)
    fig = plot_trajectories(target, agents, L, THETA0)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0
    labels = [h.get_label() for h in ax.get_legend().legend_handles]
    assert "target" in labels and "leader" in labels and "follower 4" in labels
    assert "drawn" not in ax.get_title()
    (path,) = save_figures({"trajectories": fig}, tmp_path)
    assert path == tmp_path / "trajectories.png"
    assert_png(path)


def test_plot_trajectories_subsamples_large_swarm(tmp_path):
    _, target, agents = spiral_run(1001, n_samples=30)
    fig = plot_trajectories(target, agents, L, THETA0, max_followers=40)
    ax, cbar = fig.axes
    # the drawn followers: one LineCollection coloured by index, with a labelled colour bar
    assert cbar.get_ylabel() == "follower index (40 of 1000 drawn)"
    (paths,) = [c for c in ax.collections if c.get_array() is not None and len(c.get_paths()) == 40]
    np.testing.assert_array_equal(paths.get_array(), plotting._even_choice(1, 1000, 40))
    # no line per follower: leader (3), target (3), ring, slots and legend stubs only
    assert len(ax.get_lines()) <= 12
    assert ax.get_xlabel() and ax.get_ylabel() and ax.get_title()
    (path,) = save_figures({"traj_big": fig}, tmp_path)
    assert_png(path)


def test_plot_observer_errors_few_followers(tmp_path):
    t = np.linspace(0.0, 5.0, 200)
    err = obs_errors(t, 4)
    fig = plot_observer_errors(t, err, "Target observer errors (Fig. 3)", tol=1e-2, bound=2.5)
    assert isinstance(fig, Figure) and len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    ymin, ymax = ax.get_ylim()
    # the axis ends at the decade below the smallest positive value or tol / 100 (no empty
    # decades down to LOG_FLOOR) ...
    smallest = min(err[err > 0].min(), 1e-2 / 100)
    assert smallest / 10 < ymin <= smallest and ymax >= err.max()
    # ... and the exact zeros sit on that floor, which the axes say
    follower_1 = next(line for line in ax.get_lines() if line.get_label() == "follower 1")
    assert np.asarray(follower_1.get_ydata())[-1] == ymin
    assert any("exact zeros drawn on the axis floor" in txt.get_text() for txt in ax.texts)
    labels = [line.get_label() for line in ax.get_lines()]
    assert [lab for lab in labels if lab.startswith("follower")] == [f"follower {i}" for i in
                                                                     range(1, 5)]
    assert any(lab.startswith("fixed-time bound") for lab in labels)  # within the axis: a line
    assert any(lab.startswith("tol") for lab in labels)
    (path,) = save_figures({"target_observer": fig}, tmp_path)
    assert_png(path)


def test_plot_observer_errors_bound_beyond_axis_is_annotated():
    t = np.linspace(0.0, 5.0, 50)
    fig = plot_observer_errors(t, obs_errors(t, 3), "Leader observer errors (Fig. 4)",
                               bound=75.6)
    ax = fig.axes[0]
    assert not any(line.get_label().startswith("fixed-time bound") for line in ax.get_lines())
    texts = [txt.get_text() for txt in ax.texts]
    assert any("75.6" in s and "beyond" in s for s in texts)
    assert ax.get_xlim()[1] < 20.0  # the axis is not stretched to the bound


def test_plot_observer_errors_large_m_subsamples(tmp_path):
    t = np.linspace(0.0, 5.0, 100)
    err = obs_errors(t, 1000)
    err[10, 500] = np.nan  # a NaN is a gap, not a crash
    fig = plot_observer_errors(t, err, "Target observer", tol=1e-2, max_lines=20)
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.get_lines()]
    assert "max over followers" in labels and "median over followers" in labels
    n_followers_drawn = sum(lab.startswith("follower") for lab in labels)
    assert 1 <= n_followers_drawn <= 10
    assert len(ax.get_lines()) <= 20
    assert "1000 followers" in ax.get_title()
    (path,) = save_figures({"obs_big": fig}, tmp_path)
    assert_png(path)


def test_plot_observer_errors_all_zero():
    t = np.linspace(0.0, 1.0, 10)
    fig = plot_observer_errors(t, np.zeros((10, 3)), "zeros")
    ax = fig.axes[0]
    for line in ax.get_lines():
        assert np.all(np.asarray(line.get_ydata()) >= plotting.LOG_FLOOR)
    fig.savefig(os.devnull, format="png")


@pytest.mark.parametrize("n_agents", [5, 1001])
def test_plot_formation_errors(tmp_path, n_agents):
    t, target, agents = spiral_run(n_agents, n_samples=40)
    agents[:, 0, 0:2] = target[:, 0:2] + L * np.array([math.cos(THETA0), math.sin(THETA0)])
    err = formation_errors(target, agents, L, THETA0)  # leader exactly on its slot: zeros
    fig = plot_formation_errors(t, err["distance_error"], err["slot_angle_error"])
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    ax_d, ax_a = fig.axes
    assert ax_d.get_yscale() == "log"
    assert "deg" in ax_a.get_ylabel() and ax_d.get_ylabel() and ax_a.get_xlabel()
    leader = [line for line in ax_d.get_lines() if line.get_label() == "leader"]
    assert len(leader) == 1 and np.all(np.asarray(leader[0].get_ydata()) >= plotting.LOG_FLOOR)
    if n_agents > 20:
        assert len(ax_d.get_lines()) == 3 and "envelope" in ax_d.get_title()
    else:
        assert len(ax_d.get_lines()) == n_agents
    (path,) = save_figures({f"formation_{n_agents}": fig}, tmp_path)
    assert_png(path)


def test_slot_angle_is_unwrapped_backwards_from_the_end():
    t = np.linspace(0.0, 1.0, 7)
    wrapped = np.array([3.0, 3.1, -3.1, -3.0, -1.0, 0.0, 0.1])  # passes +-pi once
    out = plotting.unwrap_from_end(wrapped)
    np.testing.assert_allclose(out[-4:], wrapped[-4:])  # the end keeps its value
    np.testing.assert_allclose(out[:2], wrapped[:2] - 2 * np.pi)  # continuous through -pi
    assert np.max(np.abs(np.diff(out))) < 2.5
    dist = np.full((7, 2), 0.5)
    fig = plot_formation_errors(t, dist, np.stack([wrapped, wrapped], axis=1))
    shown = np.asarray(fig.axes[1].get_lines()[0].get_ydata())
    np.testing.assert_allclose(shown, np.degrees(out))


def test_save_figures_pdf_svg_and_dpi(tmp_path):
    fig = plot_observer_errors(np.arange(3.0), np.ones((3, 1)), "x")
    paths = save_figures({"f": fig}, tmp_path, formats=("pdf", "svg", "png"), dpi=60)
    assert [p.name for p in paths] == ["f.pdf", "f.svg", "f.png"]
    assert (tmp_path / "f.pdf").read_bytes()[:4] == b"%PDF"
    assert b"<svg" in (tmp_path / "f.svg").read_bytes()[:400]
    from PIL import Image

    w60 = Image.open(tmp_path / "f.png").size[0]
    save_figures({"f": fig}, tmp_path, dpi=120)
    assert Image.open(tmp_path / "f.png").size[0] == pytest.approx(2 * w60, rel=0.05)
    with pytest.raises(ValueError, match="not a figure format"):
        save_figures({"f": fig}, tmp_path, formats=("jpg",))


def test_save_figures_atomic_replace_and_order(tmp_path):
    t = np.linspace(0.0, 1.0, 10)
    figs = {"b": plot_observer_errors(t, np.ones((10, 2)), "b"),
            "a.png": plot_observer_errors(t, np.ones((10, 2)) * 2, "a")}
    out = tmp_path / "new" / "dir"
    paths = save_figures(figs, out)
    assert paths == [out / "b.png", out / "a.png"]
    first = (out / "b.png").read_bytes()
    (out / "b.png").write_bytes(b"old")
    save_figures({"b": figs["b"]}, out)
    assert (out / "b.png").read_bytes()[:8] == PNG_MAGIC
    assert len((out / "b.png").read_bytes()) == pytest.approx(len(first), rel=0.05)
    assert sorted(p.name for p in out.iterdir()) == ["a.png", "b.png"]  # no temp files left
    assert oct((out / "a.png").stat().st_mode & 0o777) == oct(0o644)


def test_save_figures_rejects_bad_names_and_leaves_no_temp(tmp_path):
    fig = plot_observer_errors(np.arange(3.0), np.ones((3, 1)), "x")
    with pytest.raises(ValueError):
        save_figures({"../escape": fig}, tmp_path)
    with pytest.raises(TypeError):
        save_figures({"x": object()}, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_one_and_two_column_sizes_and_labelled_axes():
    from ti_encircle.plots import style

    t, target, agents = spiral_run(5, n_samples=20)
    err = formation_errors(target, agents, L, THETA0)
    for columns, width in ((1, style.ONE_COLUMN_IN), (2, style.TWO_COLUMN_IN)):
        figs = [plot_trajectories(target, agents, L, THETA0, columns=columns),
                plot_observer_errors(t, obs_errors(t, 4), "x", tol=1e-2, columns=columns),
                plot_formation_errors(t, err["distance_error"], err["slot_angle_error"], columns=columns)]
        for fig in figs:
            assert fig.get_size_inches()[0] == pytest.approx(width)
            for ax in fig.axes:
                assert ax.get_ylabel(), ax
            assert fig.axes[-1].get_xlabel()
    with pytest.raises(ValueError, match="columns must be 1 or 2"):
        style.figsize(3)
