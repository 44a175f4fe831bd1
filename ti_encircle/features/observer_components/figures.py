"""The observers' error components per follower: the paper's Figures 3 and 4 as printed.

Drawn when a run recorded ``output.observer_components`` (``target_obs_components``,
``leader_obs_components`` of a result, each (T, M, 3, 2)), beside the norm figures of
:func:`ti_encircle.plots.run.plot_observer_errors`. One panel per level (rows p, v, a) and axis
(columns x, y), one curve per follower, on linear axes (the components are signed). Above
``max_lines`` followers a panel shows the min-max band over followers, the median and a few evenly
chosen followers, and the title says so (the convention of :mod:`ti_encircle.plots.scale` and
:mod:`ti_encircle.plots.run`). Where the followers' observers agree their curves lie on top of
each other (the last follower's drawn over the others): the legend and a note in the panel name
the followers that coincide; a panel that is exactly zero throughout says so. Where the
transient ends before 15 % of the run, the time axis is logarithmic beyond the first sample
(:func:`ti_encircle.plots.annotate.transient_xscale`), so the transient is not squeezed into
the left edge.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ...plots.annotate import coincident_groups, declare_coincident, transient_xscale
from ...plots.style import BOUND_COLOUR, LEADER_COLOUR, figsize, follower_colour, label, styled

__all__ = ["plot_observer_components", "component_figures", "LEVELS"]

#: (symbol, unit) of the rows: the p, v, a levels of the observers.
LEVELS = (("p", "m"), ("v", "m/s"), ("a", "m/s$^2$"))
#: Followers drawn beside the band when a figure is subsampled.
FEW_LINES = 5


def _line_colour(i: int, n: int):
    from matplotlib import colormaps

    return follower_colour(i) if n <= 6 else colormaps["viridis"](0.9 * i / max(1, n - 1))


def _even(m: int, k: int) -> np.ndarray:
    if k >= m:
        return np.arange(m)
    return np.unique(np.round(np.linspace(0, m - 1, k)).astype(np.int64))


@styled
def plot_observer_components(t, components, title: str, symbol: str = r"\hat{x} - x",
                             bound: float | None = None, max_lines: int = 20,
                             columns: int = 2) -> Figure:
    """Observer error components per follower over time, one panel per level and axis.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times, s.
    components : array_like, shape (T, M, 3, 2)
        Per follower, level (p, v, a) and axis (x, y), the observer's estimate less the truth:
        ``target_obs_components`` (observer (9), Fig. 3) or ``leader_obs_components`` (observer
        (16), Fig. 4); m, m/s, m/s^2.
    title : str
        Figure title.
    symbol : str
        Mathtext of the plotted difference, for the y labels (e.g. ``\\phi - x_T``).
    bound : float, optional
        Fixed-time bound (s), (11) / (17): a vertical line in every panel when it lies within
        the time axis, else a note in the title.
    max_lines : int, default 20
        One curve per follower up to this many followers; above it, the band, the median and
        :data:`FEW_LINES` followers.
    columns : {1, 2}
        Width of a one- or two-column paper figure.

    Returns
    -------
    matplotlib.figure.Figure
        3 x 2 axes sharing the time axis.
    """
    t = np.asarray(t, dtype=np.float64)
    comp = np.asarray(components, dtype=np.float64)
    if comp.ndim != 4 or comp.shape[2:] != (3, 2) or comp.shape[0] != t.shape[0]:
        raise ValueError(f"components: expected shape (T, M, 3, 2) with T = {t.shape[0]}, got {comp.shape}")
    m = comp.shape[1]
    few = _even(m, FEW_LINES)
    fig = Figure(figsize=figsize(columns, 0.95), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    in_axis = bound is not None and t.size and t[0] <= float(bound) <= t[-1]
    for lvl, (sym, unit) in enumerate(LEVELS):
        for c, ax_name in enumerate("xy"):
            ax = axes[lvl, c]
            data = comp[:, :, lvl, c]
            if m == 0:
                ax.text(0.5, 0.5, "no followers", transform=ax.transAxes, ha="center", va="center")
            elif m <= max_lines:
                lines = []
                for q in range(m):
                    lines += ax.plot(t, data[:, q], color=_line_colour(q, m), lw=1.0,
                                     label=f"follower {q + 1}")
                if np.any(data):  # a panel of zeros says so below
                    declare_coincident(ax, lines, coincident_groups(data, log=False),
                                       list(range(1, m + 1)), note_xy=(0.02, 0.04))
            else:
                with np.errstate(all="ignore"):
                    lo, hi = np.nanmin(data, axis=1), np.nanmax(data, axis=1)
                    med = np.nanmedian(data, axis=1)
                ax.fill_between(t, lo, hi, color="0.8", lw=0, label="min-max over followers")
                for k, q in enumerate(few):
                    ax.plot(t, data[:, q], color=follower_colour(k), lw=0.7, alpha=0.8,
                            label=f"follower {q + 1}")
                ax.plot(t, med, color=LEADER_COLOUR, lw=1.3, ls="--", label="median over followers")
            ax.axhline(0.0, color="0.5", lw=0.5)
            if m and not np.any(data):  # e.g. the implicit scheme's exact consensus
                ax.text(0.5, 0.6, "exactly 0 at every sample", transform=ax.transAxes,
                        ha="center", va="bottom", fontsize="small", color="0.35")
            if in_axis:
                ax.axvline(float(bound), color=BOUND_COLOUR, lw=1.0, ls=":",
                           label=f"fixed-time bound {float(bound):.3g} s")
            ax.set_ylabel(label(f"$({symbol})_{{{sym},{ax_name}}}$", unit))
            ax.grid(True, alpha=0.25)
            if lvl == 2:
                ax.set_xlabel(label("t", "s"))
    with np.errstate(all="ignore"):
        envelope = np.nanmax(np.abs(comp.reshape(comp.shape[0], -1)), axis=1) if m else np.zeros(t.size)
    log_time = transient_xscale(axes, t, envelope)
    if log_time:
        for ax in axes[2]:
            ax.set_xlabel("$t$ (s), logarithmic beyond the first sample")
    full = title
    if m > max_lines:
        full += f"\n({m} followers: min-max band, median and {few.size} drawn)"
    if bound is not None and not in_axis:
        side = "beyond" if t.size and float(bound) > t[-1] else "before"
        full += f"\n(fixed-time bound {float(bound):.3g} s lies {side} the time axis)"
    fig.suptitle(full)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", fontsize="small", frameon=False,
                   ncol=min(len(handles), 5 if columns == 2 else 3))
    return fig


def component_figures(res, names: tuple[str, str], columns: int = 2) -> dict:
    """The error components of both observers, where recorded: ``{name: draw}``, ``draw()``
    drawing :func:`plot_observer_components` of a
    :class:`~ti_encircle.results.single.SimulationResult`, each with its bound where it applies
    (:func:`ti_encircle.plots.annotate.drawn_bound`). ``names``: of observer (9)'s figure and of
    (16)'s (:attr:`ObserverComponents.figure_names
    <ti_encircle.features.observer_components.feature.ObserverComponents.figure_names>`)."""
    from functools import partial

    from ...plots.annotate import drawn_bound

    out = {}
    for name, arr, title, sym, key in (
            (names[0], res.target_obs_components,
             "Target observer (9): error components per follower", r"\phi - x_T", "T1_max"),
            (names[1], res.leader_obs_components,
             "Leader observer (16): error components per follower", r"\hat{x} - x_0", "T2_max")):
        if arr is not None:
            out[name] = partial(plot_observer_components, res.t, arr, title, sym,
                                bound=drawn_bound(res, key)[0], columns=columns)
    return out
