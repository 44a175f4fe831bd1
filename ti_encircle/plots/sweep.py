"""The figures of ``ti-encircle sweep``, from its finished rows (the dotted metric names of
:mod:`ti_encircle.studies.rows`).

With ``followers.count`` swept: ``sweep_settling`` (each observer's settling time against M beside
its bound T1max (11) / T2max (17), log axes), ``sweep_lambda_min``, ``sweep_distance_error`` and
``sweep_wall_time`` (the simulation alone: the process' Taichi start-up and compiles, which
the first case of a process pays, are left out and named), one line per combination of the other swept values (the median over seeds,
every run a dot); otherwise ``sweep_settling`` against the first swept key. matplotlib is
imported inside the functions.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..studies.tabulate import compact, show

__all__ = ["sweep_figures", "group_rows", "axis_label", "AXIS_LABELS", "run_seconds"]

_COUNT_KEY = "followers.count"


#: Plain-language axis labels of swept keys (a key not listed is spelled out by :func:`axis_label`).
AXIS_LABELS = {
    _COUNT_KEY: "followers M",
    "topology.kind": "follower graph",
    "topology": "follower graph",
    "topology.pinned": "followers that hear the leader (pinned)",
    "topology.pinned.evenly_spaced": "followers that hear the leader (pinned, evenly spaced)",
    "topology.pinned.count": "followers that hear the leader (pinned)",
    "integration.dt": "time step (s)",
    "integration.scheme": "integration scheme",
    "integration.t_final": "horizon (s)",
    "controller.l": "desired distance to the target (m)",
    "controller.omega": "ring's rotation rate (rad/s)",
    "controller.sigma": "controller gain sigma",
    "observers.leader.kappa": "leader-observer gain kappa",
    "observers.leader.gamma": "leader-observer gain gamma",
    "observers.target.alpha": "target-observer gain alpha",
    "observers.target.beta": "target-observer gain beta",
    "observers.init.error": "initial observer error (m)",
    "observers.init.seed": "seed of the initial observer errors",
    "safety": "collision avoidance",
    "vehicle.radius": "vehicle radius (m)",
    "vehicle.max_accel": "input bound u_max (m/s^2)",
    "controller.law": "encirclement law",
}


def axis_label(key: str) -> str:
    """A plain-language label for a swept config key (never the dotted key itself)."""
    if key in AXIS_LABELS:
        return AXIS_LABELS[key]
    parts = [p for p in key.split(".") if p]
    words = " ".join(p.replace("_", " ") for p in parts[1:] or parts)
    return f"{words} ({parts[0].replace('_', ' ')})" if len(parts) > 1 else words


def _group_label(row: Mapping, keys: Sequence[str]) -> str:
    if not keys:
        return str(row.get("topology.kind", row.get("summary.topology.kind", "all")))
    parts = []
    for k in keys:
        v = row.get(k)
        if isinstance(v, Mapping) and (k == "topology" or "kind" in v):
            parts.append(compact(v))  # a whole section: its leaves say what it is
        else:
            parts.append(f"{k.split('.')[-1] if k != 'topology.kind' else 'kind'}={compact(v)}")
    return ", ".join(parts)


def group_rows(rows, keys):
    """The rows by the label of their values of ``keys`` (a legend entry each)."""
    out: dict[str, list] = {}
    for r in rows:
        out.setdefault(_group_label(r, keys), []).append(r)
    return out


def _dt(row) -> float:
    return row["final_time"] / max(1, row["n_steps"])


def _settle_shown(row, name):
    v = row[f"settling_time.{name}"]
    return (row["final_time"], True) if v is None else (max(v, _dt(row)), False)


def _median_line(ax, xs, ys, colour, label, marker="o", ls="-", alpha=1.0):
    """The median over repeats at each x, and (with several seeds) every run as a faint dot."""
    import statistics

    by_x: dict = {}
    for x, y in zip(xs, ys):
        by_x.setdefault(x, []).append(y)
    ux = sorted(by_x)
    ax.plot(ux, [statistics.median(by_x[x]) for x in ux], marker=marker, color=colour, lw=1.3,
            ms=4, label=label, ls=ls, alpha=alpha)
    if any(len(set(v)) > 1 for v in by_x.values()):  # runs that differ: each as a faint dot
        ax.plot(xs, ys, ls="none", marker=".", color=colour, alpha=0.35)


def _settling_figure(rows, x_key, groups, categorical=False):
    from matplotlib.figure import Figure

    from .style import line_colours

    ncol = 2 if len(groups) > 4 else max(1, len(groups))
    legend_rows = -(-len(groups) // ncol)
    fig = Figure(figsize=(11.0, 4.8 + 0.22 * legend_rows))
    axes = fig.subplots(1, 2, sharey=True)
    xs_all = sorted({show(r.get(x_key)) for r in rows}) if categorical else None

    def xv(r):
        return xs_all.index(show(r.get(x_key))) if categorical else r[x_key]

    for ax, name, bound, title in ((axes[0], "target_observer", "T1_max", "Target observer (9)"),
                                   (axes[1], "leader_observer", "T2_max", "Leader observer (16)")):
        for colour, (label, grp) in zip(line_colours(len(groups)), groups.items()):
            grp = sorted(grp, key=xv)
            shown = [_settle_shown(r, name) for r in grp]
            _median_line(ax, [xv(r) for r in grp], [s for s, _ in shown], colour, label)
            never = [(xv(r), s) for r, (s, nv) in zip(grp, shown) if nv]
            if never:
                ax.plot(*zip(*never), ls="none", marker="x", ms=8, color=colour)
            held = [r for r in grp if r.get(f"bounds.{bound}.applies", True) is not False]
            if held:  # issue 28: a bound is drawn only for the cases where its hypotheses hold
                _median_line(ax, [xv(r) for r in held], [r[bound] for r in held], colour,
                             "_nolegend_", marker="s", ls="--", alpha=0.6)
        ax.set_yscale("log")
        if categorical:
            ax.set_xticks(range(len(xs_all)), xs_all, rotation=30, fontsize="small")
        else:
            ax.set_xscale("log" if all(r[x_key] > 0 for r in rows) else "linear")
        ax.set_xlabel(axis_label(x_key))
        n_out = sum(r.get(f"bounds.{bound}.applies", True) is False for r in rows)
        ax.set_title(f"{title}: settling time (solid), {bound.replace('_', '')} "
                     f"({'11' if bound == 'T1_max' else '17'}) (dashed)"
                     + (f"\nthe bound does not apply to {n_out} of {len(rows)} cases (not drawn)"
                        if n_out else ""), fontsize="medium")
        ax.grid(True, which="both", alpha=0.25)
    axes[0].set_ylabel("time (s); x: not settled by t_final (drawn there)")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize="small", frameon=False)
    fig.suptitle(f"Settling time (< {rows[0]['settle_tol']:g}) against "
                 f"{'M' if x_key == _COUNT_KEY else axis_label(x_key)}", fontsize="medium")
    fig.tight_layout(rect=(0, 0.06 * legend_rows / (1 + 0.05 * legend_rows), 1, 1))
    return fig


def _metric_figure(rows, groups, key, ylabel, title, logy=True, value=None):
    from matplotlib.figure import Figure

    from .style import line_colours

    fig = Figure(figsize=(7.0, 4.8))
    ax = fig.add_subplot()
    floor = 1e-16
    for colour, (label, grp) in zip(line_colours(len(groups)), groups.items()):
        grp = sorted(grp, key=lambda r: r[_COUNT_KEY])
        ys = [value(r) if value is not None else r[key] for r in grp]
        _median_line(ax, [r[_COUNT_KEY] for r in grp],
                     [max(y, floor) if logy else y for y in ys], colour, label)
    ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel("followers M")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize="medium")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return fig


def run_seconds(row: Mapping) -> float:
    """A case's simulation wall time (s), without the process' Taichi start-up and compiles.

    ``wall_time.run_s`` where the row has it; else the total less ``wall_time.compile_s``.
    """
    if row.get("wall_time.run_s") is not None:
        return float(row["wall_time.run_s"])
    return float(row["wall_time.total_s"]) - float(row.get("wall_time.compile_s") or 0.0)


def _wall_time_figure(rows, groups):
    """The simulation's wall time against M; the cases that paid the start-up are named."""
    by_case = {id(r): r for r in rows}
    fig = _metric_figure(
        rows, groups, None, "wall time of the simulation (s)",
        "Wall time of a run against M\n(simulation only: Taichi start-up and kernel compiles excluded)",
        value=run_seconds)
    paid = [r for r in by_case.values() if (r.get("wall_time.compile_s") or 0.0) > 0.0]
    if paid:
        worst = max(paid, key=lambda r: r["wall_time.total_s"] - run_seconds(r))
        fig.axes[0].text(
            0.02, 0.98, f"start-up (Taichi init and compiles) paid by {len(paid)} case(s), the first "
            f"of each process, up to {worst['wall_time.total_s'] - run_seconds(worst):.2g} s: not drawn",
            transform=fig.axes[0].transAxes, ha="left", va="top", fontsize="x-small", color="0.3")
    return fig


def sweep_figures(rows: Sequence[Mapping], swept: Sequence[str]) -> dict:
    """See :func:`_sweep_figures`; built in the house style (:mod:`ti_encircle.plots.style`)."""
    import numpy as np
    from matplotlib.ticker import FixedFormatter

    from .style import context, plain_ticks

    with context():
        figs = _sweep_figures(rows, swept)
    for fig in figs.values():  # tick labels as plain numbers (2, 50, 0.1), not 2x10^0
        for ax in fig.axes:
            plain_ticks(ax.yaxis)
            if not isinstance(ax.xaxis.get_major_formatter(), FixedFormatter):  # not categories
                xs = set()
                for ln in ax.lines:
                    try:
                        xs |= {float(x) for x in np.asarray(ln.get_xdata(), dtype=float) if np.isfinite(x)}
                    except (TypeError, ValueError):  # non-numeric x: leave the axis be
                        xs = set(range(99))
                plain_ticks(ax.xaxis, sorted(xs) if 0 < len(xs) <= 12 else None)
    return figs


def _sweep_figures(rows: Sequence[Mapping], swept: Sequence[str]) -> dict:
    """The sweep's figures (matplotlib ``Figure`` objects) from its finished rows.

    With ``followers.count`` swept: settling times against M with the bounds, λmin(H), the final
    distance error and the wall time against M, one line per combination of the other swept keys
    (the median over seeds; every run a dot). Otherwise the settling times against the first swept
    key.
    """
    rows = [r for r in rows if r.get("status") == "ok"]
    if not rows or not swept:
        return {}
    if _COUNT_KEY in swept:
        others = [k for k in swept if k != _COUNT_KEY]
        groups = group_rows(rows, others)
        return {
            "sweep_settling": _settling_figure(rows, _COUNT_KEY, groups),
            "sweep_lambda_min": _metric_figure(rows, groups, "lambda_min_H", "lambda_min(H)",
                                               "Smallest eigenvalue of H against M"),
            "sweep_distance_error": _metric_figure(
                rows, groups, "final.distance_error_max", "max_i | |p_i - p_T| - l | (m)",
                "Final distance error against M"),
            "sweep_wall_time": _wall_time_figure(rows, groups),
        }
    x_key = swept[0]
    numeric = all(isinstance(r.get(x_key), (int, float)) and not isinstance(r.get(x_key), bool)
                  for r in rows)
    groups = group_rows(rows, swept[1:])
    return {"sweep_settling": _settling_figure(rows, x_key, groups, categorical=not numeric)}
