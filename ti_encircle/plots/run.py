"""Figures of a run: the paper's Figures 2-4 and the formation errors.

Every function returns a :class:`matplotlib.figure.Figure` built directly (no ``pyplot``), so no
GUI backend is chosen or needed and importing this module never changes the caller's backend;
:func:`save_figures` renders PNGs through Agg. Inputs are numpy arrays in the layout of a raw run
(``target`` (T, 6), ``agents`` (T, N, 6), columns ``x, y, vx, vy, ax, ay``; agent 0 the leader,
followers 1..M, N = M + 1). Large swarms are drawn subsampled or as envelopes, and the figure says
so.
"""

from __future__ import annotations

import warnings

import numpy as np
from matplotlib.figure import Figure

from ..results.metrics import slot_angles
from .files import DPI, save_figures  # noqa: F401  (callers take them from here too)
from .style import (BOUND_COLOUR, LEADER_COLOUR, TARGET_COLOUR, TOL_COLOUR, figsize, follower_colour, label,
                    log_limits, styled)

__all__ = [
    "LOG_FLOOR",
    "LEVEL_UNITS",
    "MIXED_LEVEL_LABEL",
    "plot_trajectories",
    "plot_observer_errors",
    "plot_formation_errors",
    "unwrap_from_end",
    "save_figures",
]

#: Values below this are drawn at this value on log axes (exact zeros would vanish).
LOG_FLOOR = 1e-16

# Followers drawn individually beside the max / median envelope when a plot is subsampled.
_FEW_LINES = 5

_TARGET_COLOUR = TARGET_COLOUR
_LEADER_COLOUR = LEADER_COLOUR


def _even_choice(start: int, stop: int, k: int) -> np.ndarray:
    """Up to k integers evenly spread over [start, stop] inclusive (both ends kept when k >= 2)."""
    count = stop - start + 1
    if count <= 0 or k <= 0:
        return np.zeros(0, dtype=np.int64)
    if k >= count:
        return np.arange(start, stop + 1, dtype=np.int64)
    return np.unique(np.round(np.linspace(start, stop, k)).astype(np.int64))


def _follower_colours(n: int):
    """n distinct colours for follower lines: the house palette up to 6, viridis above."""
    return [_line_colour(i, n) for i in range(n)]


def _line_colour(i: int, n: int):
    """Colour of line i of n: the colour-blind-safe palette up to 6 lines, viridis above."""
    from matplotlib import colormaps

    if n <= 6:
        return follower_colour(i)
    return colormaps["viridis"](0.9 * i / max(1, n - 1))


def _nan_stat(fn, a: np.ndarray) -> np.ndarray:
    """fn (a NaN-ignoring reduction) over axis 1; rows that are all NaN give NaN, silently."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return fn(a, axis=1)


def _check_time_series(t, error, name: str) -> tuple[np.ndarray, np.ndarray]:
    """t (T,) and a (T, M) or (T,) series -> float arrays with error 2-D."""
    t = np.asarray(t, dtype=np.float64)
    error = np.asarray(error, dtype=np.float64)
    if error.ndim == 1:
        error = error[:, None]
    if t.ndim != 1 or error.ndim != 2 or error.shape[0] != t.shape[0] or t.size == 0:
        raise ValueError(f"{name} must have shape (T, M) with T = len(t) >= 1; got t {t.shape}, "
                         f"{name} {error.shape}")
    return t, error


@styled
def plot_trajectories(target, agents, l: float, theta0: float, max_followers: int = 50,
                      columns: int = 2) -> Figure:
    """Trajectories of the target, leader and followers in the plane (the paper's Figure 2).

    Draws the target path, the leader path and the follower paths, a marker at every start
    (circle) and final position (filled), and the final desired ring: the circle of radius ``l``
    about the final target position with the slots ``theta0 + 2 pi i / N`` of the agents drawn
    ((18)-(19), erratum 5). Equal aspect. Up to 10 drawn followers get one colour and legend
    entry each; more are coloured by index on viridis with a colour bar.

    Parameters
    ----------
    target : array_like, shape (T, 6)
        Target states (m, m/s, m/s^2).
    agents : array_like, shape (T, N, 6)
        Agent states; row 0 the leader.
    l : float
        Desired distance from the target (m).
    theta0 : float
        Leader's desired angle about the target (rad).
    max_followers : int, default 50
        At most this many followers are drawn, chosen evenly over 1..M (first and last kept);
        the title and colour bar say so when fewer than M are drawn (see
        :func:`ti_encircle.plots.scale.plot_snapshots` for every agent at chosen times).
    columns : {1, 2}
        Width of a one- or two-column paper figure (:func:`ti_encircle.plots.style.figsize`).

    Returns
    -------
    matplotlib.figure.Figure
        One axes (and a colour bar above 10 drawn followers).
    """
    from matplotlib import colormaps
    from matplotlib.collections import LineCollection
    from matplotlib.colors import Normalize

    target = np.asarray(target, dtype=np.float64)
    agents = np.asarray(agents, dtype=np.float64)
    if target.ndim != 2 or target.shape[1] < 2 or agents.ndim != 3 or agents.shape[2] < 2:
        raise ValueError(f"expected target (T, 6) and agents (T, N, 6); got {target.shape}, "
                         f"{agents.shape}")
    if target.shape[0] != agents.shape[0] or target.shape[0] == 0 or agents.shape[1] == 0:
        raise ValueError(f"target and agents must share T >= 1 samples; got {target.shape}, "
                         f"{agents.shape}")
    if max_followers < 0:
        raise ValueError(f"max_followers must be >= 0, got {max_followers}")
    n_agents = agents.shape[1]
    n_followers = n_agents - 1
    drawn = _even_choice(1, n_followers, int(max_followers))
    subsampled = drawn.size < n_followers

    fig = Figure(figsize=figsize(columns, 0.78), layout="constrained")
    k = 1.0 if columns == 2 else 0.6  # marker scale
    ax = fig.add_subplot()
    big = drawn.size > 10
    if big:  # one LineCollection coloured by follower index, with a colour bar
        cmap = colormaps["viridis"]
        norm = Normalize(1, max(n_followers, 2))
        paths = agents[:, drawn, 0:2].transpose(1, 0, 2)
        lc = LineCollection(list(paths), cmap=cmap, norm=norm, linewidths=0.6, alpha=0.75)
        lc.set_array(drawn.astype(float))
        ax.add_collection(lc)
        cols = cmap(norm(drawn))
        ax.scatter(paths[:, 0, 0], paths[:, 0, 1], s=10, facecolors="none", edgecolors=cols, lw=0.7)
        ax.scatter(paths[:, -1, 0], paths[:, -1, 1], s=8, c=cols, zorder=3)
        cb = fig.colorbar(lc, ax=ax, shrink=0.85, pad=0.01)
        cb.set_label("follower index" + (f" ({drawn.size} of {n_followers} drawn)" if subsampled else ""))
    else:
        for q, i in enumerate(drawn):
            c = follower_colour(q)
            path = agents[:, i, 0:2]
            ax.plot(path[:, 0], path[:, 1], color=c, lw=1.2, label=f"follower {i}")
            ax.plot(path[0, 0], path[0, 1], "o", mfc="none", mec=c, ms=6 * k)
            ax.plot(path[-1, 0], path[-1, 1], "o", color=c, ms=6 * k)
        if subsampled and drawn.size > 0:
            ax.plot([], [], " ", label=f"({drawn.size} of {n_followers} followers drawn)")

    ax.plot(agents[:, 0, 0], agents[:, 0, 1], color=_LEADER_COLOUR, lw=2.0, label="leader")
    ax.plot(agents[0, 0, 0], agents[0, 0, 1], "o", mfc="none", mec=_LEADER_COLOUR, ms=8 * k)
    ax.plot(agents[-1, 0, 0], agents[-1, 0, 1], "o", color=_LEADER_COLOUR, ms=8 * k)

    ax.plot(target[:, 0], target[:, 1], color=_TARGET_COLOUR, lw=1.5, ls="--", label="target")
    ax.plot(target[0, 0], target[0, 1], "s", mfc="none", mec=_TARGET_COLOUR, ms=8 * k)
    ax.plot(target[-1, 0], target[-1, 1], "s", color=_TARGET_COLOUR, ms=8 * k)

    # Final desired ring, (18)-(19): radius l about the final target, slots theta0 + 2 pi i / N.
    centre = target[-1, 0:2]
    phi = np.linspace(0.0, 2.0 * np.pi, 361)
    ax.plot(centre[0] + l * np.cos(phi), centre[1] + l * np.sin(phi), color="0.45", lw=1.0,
            ls=":", label=f"desired ring ($l$ = {l:g} m) at the end")
    shown = np.concatenate(([0], drawn))
    slots = slot_angles(theta0, n_agents)[shown]
    ax.plot(centre[0] + l * np.cos(slots), centre[1] + l * np.sin(slots), "x", color="0.25",
            ms=(7 if not big else 4) * k, ls="none",
            label="slots (19)" + (" of the drawn agents" if subsampled else ""))

    ax.plot([], [], "o", mfc="none", mec="0.3", ls="none", label="start")
    ax.plot([], [], "o", color="0.3", ls="none", label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    ax.set_xlabel(label("x", "m"))
    ax.set_ylabel(label("y", "m"))
    ax.set_title(f"Encirclement trajectories, N = {n_agents} agents")
    ax.grid(True, alpha=0.3)
    if big or columns == 1:  # below the axes, where it hides no path
        fig.legend(loc="outside lower center", fontsize="small", ncol=4 if columns == 2 else 3,
                   frameon=False)
    else:
        ax.legend(loc="best", fontsize="small", framealpha=0.85)
    return fig


#: (symbol, unit) of the observers' levels p, v, a.
LEVEL_UNITS = (("p", "m"), ("v", "m/s"), ("a", "m/s$^2$"))

#: The y label of an error that is the largest of the three levels' norms (mixed units).
MIXED_LEVEL_LABEL = ("observer error $\\max(\\|e_p\\|, \\|e_v\\|, \\|e_a\\|)$\n"
                     "(m, m/s, m/s$^2$: the largest level)")


@styled
def plot_observer_errors(t, error, title: str, tol: float | None = None,
                         bound: float | None = None, max_lines: int = 20, columns: int = 2,
                         components=None) -> Figure:
    """Observer error per follower over time on a log axis (the paper's Figures 3 and 4).

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times (s).
    error : array_like, shape (T, M) or (T,)
        Observer error of each follower, e.g. ``target_obs_error`` (Fig. 3) or
        ``leader_obs_error`` (Fig. 4) of a raw run: the largest over the levels p, v, a of the
        error's 2-norm, so a number in m, m/s or m/s^2, whichever level is largest (the y label
        says so). The log axis spans the data's meaningful range
        (:func:`ti_encircle.plots.style.log_limits`); values below its floor (zeros included) are
        drawn on the floor, and the axes say so.
    title : str
        Axes title.
    tol : float, optional
        Tolerance drawn as a horizontal line.
    bound : float, optional
        Fixed-time bound (s), (11)/(17): a vertical line when it lies within the time axis, else
        a note that it lies beyond it.
    max_lines : int, default 20
        With M <= max_lines one line per follower; above, the max and median over followers
        and a few evenly chosen followers, and the title says so.
    columns : {1, 2}
        Width of a one- or two-column paper figure.
    components : array_like, shape (T, M, 3, 2), optional
        The error's components per level (p, v, a) and axis (``output.observer_components``).
        Given, the figure has one panel per level, each the level's norm in its own unit (m,
        m/s, m/s^2), instead of the one panel of the mixed maximum.

    Returns
    -------
    matplotlib.figure.Figure
        One axes (three with ``components``). Where the transient ends before 15 % of the time
        axis, an inset (:func:`ti_encircle.plots.annotate.add_transient_inset`) zooms onto it;
        followers whose curves coincide are named in the legend and in a note.
    """
    t, error = _check_time_series(t, error, "error")
    if components is None:
        fig = Figure(figsize=figsize(columns, 0.6), layout="constrained")
        ax = fig.add_subplot()
        panels = [(ax, error, MIXED_LEVEL_LABEL)]
    else:
        comp = np.asarray(components, dtype=np.float64)
        if comp.ndim != 4 or comp.shape[:2] != error.shape or comp.shape[2:] != (3, 2):
            raise ValueError(f"components must have shape (T, M, 3, 2) = {(*error.shape, 3, 2)}; "
                             f"got {comp.shape}")
        norms = np.hypot(comp[..., 0], comp[..., 1])  # (T, M, 3)
        fig = Figure(figsize=figsize(columns, 1.05), layout="constrained")
        axes = fig.subplots(3, 1, sharex=True)
        panels = [(axes[k], norms[:, :, k], rf"$\|e_{sym}\|$ ({unit})")
                  for k, (sym, unit) in enumerate(LEVEL_UNITS)]
    n_followers = error.shape[1]
    for k, (ax, data, ylabel) in enumerate(panels):
        _error_panel(ax, t, data, tol, bound if k == 0 else None, max_lines, columns)
        ax.set_ylabel(ylabel)
        if bound is not None and k > 0 and t[0] <= float(bound) <= t[-1]:
            ax.axvline(float(bound), color=BOUND_COLOUR, lw=1.2, ls=":")
    panels[-1][0].set_xlabel(label("t", "s"))
    full_title = title if n_followers <= max_lines else (
        f"{title}\n({n_followers} followers: max, median and "
        f"{_even_choice(0, n_followers - 1, _FEW_LINES).size} drawn)")
    if components is not None:
        full_title += "\n(per level: the norm of each level's error, in its unit)"
    panels[0][0].set_title(full_title)
    handles, labels = panels[0][0].get_legend_handles_labels()
    n_entries = len(handles)
    fig.legend(handles, labels, loc="outside lower center", fontsize="small", frameon=False,
               ncol=min(n_entries, 5 if columns == 2 else 3) if n_entries <= 10 else 4)
    return fig


def _error_panel(ax, t, error, tol, bound, max_lines, columns) -> None:
    """One log panel of per-follower errors: lines (or envelope), tolerance, bound, notes, inset."""
    from .annotate import add_transient_inset, coincident_groups, declare_coincident

    n_followers = error.shape[1]
    few = _even_choice(0, n_followers - 1, _FEW_LINES)
    drawn = error if n_followers <= max_lines else np.concatenate(
        [error[:, few], _nan_stat(np.nanmax, error)[:, None], _nan_stat(np.nanmedian, error)[:, None]], axis=1)
    # the floor: the smallest drawn value, or two decades below the tolerance if lower
    lo, hi = log_limits(drawn, LOG_FLOOR, extra=(tol, None if tol is None else tol / 100.0))
    finite = drawn[np.isfinite(drawn)]
    below = finite[finite < lo]
    shown = np.clip(error, lo, None)  # NaN stays NaN (a gap), zeros sit on the floor
    curves = []
    if n_followers <= max_lines:
        for q in range(n_followers):
            curves += ax.plot(t, shown[:, q], color=_line_colour(q, n_followers), lw=1.2,
                              label=f"follower {q + 1}")
        declare_coincident(ax, curves, coincident_groups(shown, log=True, lo=lo),
                           list(range(1, n_followers + 1)), note_xy=(0.02, 0.1))
    else:
        for k, q in enumerate(few):
            curves += ax.plot(t, shown[:, q], color=follower_colour(k), lw=0.7, alpha=0.7,
                              label=f"follower {q + 1}")
        curves += ax.plot(t, _nan_stat(np.nanmax, shown), color="black", lw=1.8,
                          label="max over followers")
        curves += ax.plot(t, _nan_stat(np.nanmedian, shown), color=_LEADER_COLOUR, lw=1.5, ls="--",
                          label="median over followers")
    ax.set_yscale("log")
    ax.set_ylim(lo, hi)
    hlines = []
    if tol is not None:
        kw = dict(color=TOL_COLOUR, lw=1.0, ls="-.")
        ax.axhline(float(tol), label=f"tol = {tol:g}", **kw)
        hlines.append((float(tol), kw))
    if bound is not None:
        bound = float(bound)
        if t[0] <= bound <= t[-1]:
            ax.axvline(bound, color=BOUND_COLOUR, lw=1.2, ls=":",
                       label=f"fixed-time bound {bound:.3g} s")
        else:
            side = "beyond" if bound > t[-1] else "before"
            ax.text(0.98, 0.97, f"fixed-time bound {bound:.3g} s ({side} the axis)",
                    transform=ax.transAxes, ha="right", va="top", fontsize="small",
                    color=BOUND_COLOUR,
                    bbox=dict(boxstyle="round", fc="white", ec=BOUND_COLOUR, alpha=0.8))
    if finite.size and not finite.any():  # e.g. the implicit scheme's exact consensus
        ax.text(0.5, 0.5, "exactly 0 at every sample", transform=ax.transAxes, ha="center",
                va="center", fontsize="small", color="0.35")
    if below.size:
        what = "exact zeros" if not below.any() else f"values below {lo:.0e}"
        ax.text(0.98, 0.03, f"{what} drawn on the axis floor ({lo:.0e})", transform=ax.transAxes,
                ha="right", va="bottom", fontsize="x-small", color="0.35")
    ax.grid(True, which="both", alpha=0.25)
    add_transient_inset(ax, t, _nan_stat(np.nanmax, shown), curves, floor=lo, hlines=hlines,
                        bounds=(0.5, 0.3, 0.47, 0.52) if columns == 2 else (0.45, 0.3, 0.52, 0.52))


def unwrap_from_end(angle) -> np.ndarray:
    """Angles (rad), shape (T, K), unwrapped along time so that the last sample keeps its value.

    A slot-angle error wrapped to (-pi, pi] jumps by 2 pi when an agent passes the far side of
    its slot; unwrapped backwards from ``t_final``, the curve is continuous and still ends at the
    final error (near 0 for an agent on its slot). Columns holding NaN are left as they are.
    """
    a = np.asarray(angle, dtype=np.float64)
    if a.ndim == 1:
        return unwrap_from_end(a[:, None])[:, 0]
    out = a.copy()
    ok = np.all(np.isfinite(a), axis=0)
    if ok.any():
        out[:, ok] = np.unwrap(a[::-1, ok], axis=0)[::-1]
    return out


@styled
def plot_formation_errors(t, distance_error, slot_angle_error, max_lines: int = 20,
                          columns: int = 2) -> Figure:
    """Formation errors over time: |distance error| (log) and slot angle error (deg, unwrapped).

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times (s).
    distance_error : array_like, shape (T, N)
        ``||p_i - p_T|| - l`` (m), column 0 the leader (see ``metrics.formation_errors``).
    slot_angle_error : array_like, shape (T, N)
        Slot angle error (rad), column 0 the leader; drawn in degrees, unwrapped backwards from
        the end (:func:`unwrap_from_end`), so a curve does not jump by 360 deg.
    max_lines : int, default 20
        With N <= max_lines one line per agent; above, the leader, the max / median of
        |error| over followers (top) and the min-max band and median over followers (bottom).
    columns : {1, 2}
        Width of a one- or two-column paper figure.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes sharing the time axis.
    """
    t, dist = _check_time_series(t, distance_error, "distance_error")
    _, ang = _check_time_series(t, slot_angle_error, "slot_angle_error")
    if dist.shape != ang.shape:
        raise ValueError(f"distance_error and slot_angle_error shapes differ: {dist.shape} vs "
                         f"{ang.shape}")
    n_agents = dist.shape[1]
    d = np.abs(dist)
    lo, hi = log_limits(d if n_agents <= max_lines else np.stack(
        [d[:, 0], _nan_stat(np.nanmax, d[:, 1:]), _nan_stat(np.nanmedian, d[:, 1:])], axis=1), LOG_FLOOR)
    dist_abs = np.clip(np.abs(dist), lo, None)
    ang_deg = np.degrees(unwrap_from_end(ang))

    fig = Figure(figsize=figsize(columns, 0.8), layout="constrained")
    ax_d, ax_a = fig.subplots(2, 1, sharex=True)
    if n_agents <= max_lines:
        from .annotate import coincident_groups, declare_coincident

        d_lines, a_lines = [], []
        for i in range(1, n_agents):
            c = _line_colour(i - 1, n_agents - 1)
            d_lines += ax_d.plot(t, dist_abs[:, i], color=c, lw=1.0, label=f"follower {i}")
            a_lines += ax_a.plot(t, ang_deg[:, i], color=c, lw=1.0)
        numbers = list(range(1, n_agents))
        declare_coincident(ax_d, d_lines, coincident_groups(dist_abs[:, 1:], log=True, lo=lo), numbers)
        declare_coincident(ax_a, a_lines, coincident_groups(ang_deg[:, 1:], log=False), numbers)
        suffix = ""
    else:
        f_d, f_a = dist_abs[:, 1:], ang_deg[:, 1:]
        ax_d.plot(t, _nan_stat(np.nanmax, f_d), color="black", lw=1.5, label="followers: max")
        ax_d.plot(t, _nan_stat(np.nanmedian, f_d), color=follower_colour(0), lw=1.2, ls="--",
                  label="followers: median")
        ax_a.fill_between(t, _nan_stat(np.nanmin, f_a), _nan_stat(np.nanmax, f_a),
                          color=follower_colour(0), alpha=0.25, lw=0, label="followers: min-max")
        ax_a.plot(t, _nan_stat(np.nanmedian, f_a), color=follower_colour(0), lw=1.2, ls="--",
                  label="followers: median")
        suffix = f" ({n_agents - 1} followers as envelope)"
    ax_d.plot(t, dist_abs[:, 0], color=_LEADER_COLOUR, lw=2.2, label="leader")
    ax_a.plot(t, ang_deg[:, 0], color=_LEADER_COLOUR, lw=2.2, label="leader")
    ax_d.set_yscale("log")
    ax_d.set_ylim(lo, hi)
    ax_d.set_ylabel(r"$|\,\|p_i - p_T\| - l\,|$ (m)")
    ax_d.set_title(f"Formation errors, N = {n_agents} agents{suffix}")
    ax_d.grid(True, which="both", alpha=0.25)
    ax_d.legend(loc="upper right", fontsize="small", ncol=2 if n_agents > 6 else 1, framealpha=0.85)
    ax_a.axhline(0.0, color="0.5", lw=0.8)
    ax_a.set_ylabel(r"slot angle error $\theta_i - \theta_i^*$ (deg)")
    ax_a.set_xlabel(label("t", "s"))
    ax_a.grid(True, alpha=0.25)
    ax_a.legend(loc="upper right", fontsize="small", framealpha=0.85)
    return fig
