"""The figures of ``ti-encircle compare``, from its :class:`~ti_encircle.studies.compare.CompareResult`.

- :func:`plot_observer_errors` -- both observers' errors (max over followers) against time, one
  line per topology (the median over seeds, the band their min-max);
- :func:`plot_settling` -- per topology, the settling time of (9) beside T1max (11) and of (16)
  beside T2max (17), log axis, "never" hatched at t_final.

The table's metrics carry the names of :mod:`ti_encircle.studies.rows`
(``settling_time.leader_observer``, ...). matplotlib is imported inside the functions.
"""

from __future__ import annotations

import numpy as np

__all__ = ["plot_observer_errors", "plot_settling"]


def _curves(result, label: str, which: str):
    group = [r for r in result.runs if r.spec.label == label]
    data = np.stack([getattr(r, which) for r in group])
    return group[0].t, data


def plot_observer_errors(result):
    """Both observers' errors (max over followers), one line per topology, log scale.

    With several seeds the line is the median over seeds and the band their min-max.
    """
    from .style import context

    with context():
        return _plot_observer_errors(result)


def _plot_observer_errors(result):
    from matplotlib.figure import Figure

    from .run import LOG_FLOOR

    labels = result.order
    from .style import line_colours

    colours = line_colours(len(labels))
    fig = Figure(figsize=(9.0, 7.5))
    axes = fig.subplots(2, 1, sharex=True)
    tol = result.setup["settle_tol"]
    k = result.setup["n_seeds"]
    from .style import log_limits

    for ax, which, title in (
            (axes[0], "target_error_max", "Target observer (9)"),
            (axes[1], "leader_error_max", "Leader observer (16)")):
        lo, hi = log_limits(np.concatenate([_curves(result, lb, which)[1].ravel() for lb in labels]),
                            LOG_FLOOR, extra=(tol, tol / 100.0))
        ax.set_ylim(lo, hi)
        for colour, label in zip(colours, labels):
            t, data = _curves(result, label, which)
            data = np.clip(data, lo, None)  # exact zeros drawn on the axis floor
            lmin = next(r for r in result.table if r["topology"] == label)["lambda_min_H"]["median"]
            ax.plot(t, np.median(data, axis=0), color=colour, lw=1.3,
                    label=f"{label} ($\\lambda_{{\\min}}(H)$ = {lmin:.3g})")
            if k > 1:
                ax.fill_between(t, data.min(axis=0), data.max(axis=0), color=colour, alpha=0.15, lw=0)
        ax.axhline(tol, color="black", lw=0.9, ls="-.", label=f"tol = {tol:g}")
        ax.set_yscale("log")
        ax.set_ylabel("largest error over followers\n$\\max(\\|e_p\\|, \\|e_v\\|, \\|e_a\\|)$ (m, m/s, m/s$^2$)")
        ax.set_title(title + (f", median over {k} seeds (band: min-max)" if k > 1 else ""),
                     fontsize="medium")
        ax.grid(True, which="both", alpha=0.25)
    axes[1].set_xlabel("t (s)")
    axes[0].legend(loc="upper right", fontsize="small", ncol=2 if len(labels) > 4 else 1)
    fig.suptitle(f"Observer errors by topology, {result.setup['n_followers']} followers", fontsize="medium")
    fig.tight_layout()
    return fig


def plot_settling(result):
    """Bar chart per topology: settling time of (9) beside T1max, of (16) beside T2max (log y).

    A settling time of "never" is drawn hatched up to t_final; 0 (never above the tolerance) at
    dt. With several seeds the bar is the median and the whisker the min-max.
    """
    from .style import context, plain_ticks

    with context():
        fig = _plot_settling(result)
    plain_ticks(fig.axes[0].yaxis)
    return fig


def _plot_settling(result):
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    labels = result.order
    t_final, dt = result.setup["t_final"], result.setup["dt"]
    bars = (("settling_time.target_observer", "settle (9)", "tab:blue", 1.0),
            ("T1_max", "T1max (11)", "tab:blue", 0.35),
            ("settling_time.leader_observer", "settle (16)", "tab:orange", 1.0),
            ("T2_max", "T2max (17)", "tab:orange", 0.35))
    fig = Figure(figsize=(max(7.0, 1.1 * len(labels) + 2.0), 5.0))
    ax = fig.add_subplot()
    x = np.arange(len(labels))
    width = 0.2
    for b, (key, name, colour, alpha) in enumerate(bars):
        for i, label in enumerate(labels):
            trow = next(r for r in result.table if r["topology"] == label)
            st = trow[key]
            never = st["median"] is None
            if not trow.get("bounds_apply", {}).get(key, True):  # issue 28: hypotheses fail
                ax.text(x[i] + (b - 1.5) * width, t_final, "does not apply", rotation=90,
                        ha="center", va="top", fontsize="x-small", color=colour)
                continue

            def shown(v):
                return t_final if v is None else max(v, dt)

            h = shown(st["median"])
            xi = x[i] + (b - 1.5) * width
            ax.bar(xi, h, width, color=colour, alpha=alpha if not never else 0.15,
                   hatch="//" if never else None, edgecolor=colour, lw=0.8)
            if result.setup["n_seeds"] > 1 and st["min"] != st["max"]:
                lo, hi = shown(st["min"]), shown(st["max"])
                ax.errorbar(xi, h, yerr=[[h - lo], [hi - h]], color="black", lw=0.8, capsize=2)
            if never:
                ax.text(xi, h, "never", rotation=90, ha="center", va="bottom", fontsize="x-small")
    ax.axhline(t_final, color="0.4", lw=0.8, ls=":")
    ax.set_yscale("log")
    lowest = min([max(r[key]["min"], dt) for r in result.table for key, *_ in bars
                  if r[key]["min"] is not None] + [t_final])
    ax.set_ylim(bottom=lowest / 3.0)
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=25, ha="right", fontsize="small")
    ax.set_ylabel("time (s)")
    ax.set_title(f"Settling time beside the fixed-time bound, {result.setup['n_followers']} followers "
                 f"(t_final = {t_final:g} s dotted)", fontsize="medium")
    handles = [Patch(color=c, alpha=a, label=n) for _, n, c, a in bars]
    handles.append(Patch(facecolor="white", edgecolor="0.3", hatch="//",
                         label="not settled by t_final (drawn at t_final)"))
    ax.legend(handles=handles, loc="upper left", fontsize="small", ncol=3)
    ax.grid(True, axis="y", which="both", alpha=0.25)
    fig.tight_layout()
    return fig
