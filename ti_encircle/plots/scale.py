"""Figures of large swarms: every agent at chosen times (snapshots) and where the swarm went (density).

:func:`ti_encircle.plots.run.plot_trajectories` draws at most ``max_followers`` paths; these two
show all agents without a line per agent (one scatter per panel, one 2-D histogram), so they stay
cheap at 10^4-10^5 agents. Inputs are in the layout of a run: ``t`` (T,) s, ``target`` (T, 6),
``agents`` (T, N, 6), agent 0 the leader.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from ..results.metrics import slot_angles
from .style import LEADER_COLOUR, TARGET_COLOUR, figsize, label, styled

__all__ = ["snapshot_indices", "plot_snapshots", "plot_density"]


def snapshot_indices(t, times: Sequence[float]) -> np.ndarray:
    """The recorded samples nearest to ``times`` (s), shape (len(times),).

    Raises
    ------
    ValueError
        A time outside [t[0], t[-1]] (by more than half a sample), or no times.
    """
    t = np.asarray(t, dtype=np.float64)
    times = [float(x) for x in times]
    if not times:
        raise ValueError("give at least one snapshot time")
    half = 0.5 * (t[1] - t[0]) if t.size > 1 else 0.0
    bad = [x for x in times if not (t[0] - half <= x <= t[-1] + half)]
    if bad:
        raise ValueError(f"snapshot times {bad} lie outside the run (t = {t[0]:g} .. {t[-1]:g} s)")
    return np.array([int(np.argmin(np.abs(t - x))) for x in times])


@styled
def plot_snapshots(t, target, agents, l: float, theta0: float, times: Sequence[float],
                   columns: int = 2) -> Figure:
    """Every agent's position at chosen times, one panel per time, on shared axes.

    Followers are coloured by index (viridis, one colour bar), the leader vermillion, the target
    a black square with the desired ring of radius ``l`` about it and, up to 200 agents, the slots
    ``theta0 + 2 pi i / N`` (18)-(19).

    Parameters
    ----------
    t : array_like, shape (T,)
    target : array_like, shape (T, 6)
    agents : array_like, shape (T, N, 6)
    l : float
        Desired distance (m).
    theta0 : float
        Leader's slot angle (rad).
    times : sequence of float
        Snapshot times (s); each is drawn at the nearest recorded sample, named in its title.
    columns : {1, 2}

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    t = np.asarray(t, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    agents = np.asarray(agents, dtype=np.float64)
    idx = snapshot_indices(t, times)
    k = len(idx)
    ncol = min(k, 4 if columns == 2 else 2)
    nrow = math.ceil(k / ncol)
    w, _ = figsize(columns)
    fig = Figure(figsize=(w, w / ncol * nrow * 1.02 + 0.9), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False)).ravel()
    n = agents.shape[1]
    m = n - 1
    cmap = colormaps["viridis"]
    norm = Normalize(1, max(m, 2))
    size = float(np.clip(150.0 / math.sqrt(n), 0.3, 25.0))
    phi = np.linspace(0.0, 2 * np.pi, 181)
    slots = slot_angles(theta0, n)
    sc = None
    for ax, j in zip(axes, idx):
        c = target[j, :2]
        ax.plot(c[0] + l * np.cos(phi), c[1] + l * np.sin(phi), color="0.5", lw=0.8, ls=":")
        if n <= 200:
            ax.plot(c[0] + l * np.cos(slots), c[1] + l * np.sin(slots), "x", color="0.35",
                    ms=3, ls="none")
        sc = ax.scatter(agents[j, 1:, 0], agents[j, 1:, 1], s=size, c=np.arange(1, n), cmap=cmap,
                        norm=norm, edgecolors="none", rasterized=n > 2000)
        ax.plot(agents[j, 0, 0], agents[j, 0, 1], "o", color=LEADER_COLOUR, ms=5)
        ax.plot(c[0], c[1], "s", color=TARGET_COLOUR, ms=4)
        ax.set_title(f"$t$ = {t[j]:.3g} s")
        ax.set_aspect("equal", adjustable="box")
    for ax in axes[k:]:
        ax.set_visible(False)
    for ax in axes[:k]:
        if ax.get_subplotspec().is_last_row() or ax is axes[k - 1]:
            ax.set_xlabel(label("x", "m"))
        if ax.get_subplotspec().is_first_col():
            ax.set_ylabel(label("y", "m"))
    if sc is not None and m > 0:
        fig.colorbar(sc, ax=list(axes[:k]), shrink=0.9, label="follower index")
    fig.suptitle(f"Snapshots of all N = {n} agents (leader vermillion, target black square, ring "
                 f"$l$ = {l:g} m)")
    return fig


@styled
def plot_density(target, agents, bins: int = 200, columns: int = 2) -> Figure:
    """Where the followers were: a 2-D histogram of every recorded follower position (log colour).

    Parameters
    ----------
    target : array_like, shape (T, 6)
    agents : array_like, shape (T, N, 6)
    bins : int
        Bins per axis.
    columns : {1, 2}

    Returns
    -------
    matplotlib.figure.Figure
        The histogram (samples per bin) with the leader's and the target's paths over it.
    """
    from matplotlib.colors import LogNorm

    target = np.asarray(target, dtype=np.float64)
    agents = np.asarray(agents, dtype=np.float64)
    pos = agents[:, 1:, :2].reshape(-1, 2)
    pos = pos[np.all(np.isfinite(pos), axis=1)]
    fig = Figure(figsize=figsize(columns, 0.8), layout="constrained")
    ax = fig.add_subplot()
    if pos.size:
        _, _, _, im = ax.hist2d(pos[:, 0], pos[:, 1], bins=bins, norm=LogNorm(), cmap="viridis")
        fig.colorbar(im, ax=ax, shrink=0.85, label="follower samples per bin")
    ax.plot(agents[:, 0, 0], agents[:, 0, 1], color=LEADER_COLOUR, lw=1.5, label="leader")
    ax.plot(target[:, 0], target[:, 1], color="white", lw=2.5)
    ax.plot(target[:, 0], target[:, 1], color=TARGET_COLOUR, lw=1.2, ls="--", label="target")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(label("x", "m"))
    ax.set_ylabel(label("y", "m"))
    ax.set_title(f"Follower density over the run, {agents.shape[1] - 1} followers x {agents.shape[0]} samples")
    ax.legend(loc="upper left", fontsize="small", framealpha=0.85)
    return fig
