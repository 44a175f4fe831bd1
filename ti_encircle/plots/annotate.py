"""What a figure must say about its own curves: where the transient is, and which curves coincide.

- :func:`settle_time` -- when a decaying error reaches (within a decade) its late level, read from
  the data; :func:`add_transient_inset` draws a zoomed inset over the transient when it fills less
  than :data:`SQUEEZED` of the time axis (and :func:`transient_xscale` the same choice as a
  symmetric-log time axis, for figures of many small panels);
- :func:`coincident_groups` -- curves that lie on top of each other at the figure's resolution,
  and :func:`declare_coincident` the legend label and note that name the hidden ones;
- :func:`drawn_bound` -- a fixed-time bound as a figure draws it, or the title note saying that
  its hypotheses fail on the run (issue 28).

Every function works on numpy arrays and existing matplotlib axes; nothing here imports pyplot.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["SQUEEZED", "settle_time", "transient_window", "add_transient_inset", "transient_xscale",
           "coincident_groups", "group_name", "declare_coincident", "INSET_LABEL", "drawn_bound"]

#: A transient that ends before this fraction of the time axis gets an inset (or a log time axis).
SQUEEZED = 0.15
#: ``Axes.get_label()`` of the transient inset (so tests and callers can find it).
INSET_LABEL = "transient inset"
#: Curves closer than this everywhere coincide: decades on a log axis, else a fraction of the
#: axis' data range (about a line width on a 7 in figure).
LOG_TOL_DECADES = 0.01
LINEAR_TOL_FRACTION = 2e-3


def settle_time(t, envelope, floor: float | None = None, factor: float = 10.0) -> float | None:
    """The last time the envelope lies more than ``factor`` above its late level, s.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times (s).
    envelope : array_like, shape (T,)
        A non-negative decaying signal (e.g. the max over followers of an error). NaN is ignored.
    floor : float, optional
        Values below this (the log axis' floor) count as the floor.
    factor : float
        "Settled" means within this factor of the late level (the largest value over the last 5 %
        of the samples).

    Returns
    -------
    float or None
        None when the signal never leaves its late band (nothing to zoom into) or has no finite
        samples.
    """
    t = np.asarray(t, dtype=np.float64)
    e = np.abs(np.asarray(envelope, dtype=np.float64))
    ok = np.isfinite(e)
    if t.size < 3 or not ok.any():
        return None
    if floor is not None:
        e = np.where(ok, np.maximum(e, floor), e)
    tail = e[-max(1, t.size // 20):]
    tail = tail[np.isfinite(tail)]
    late = float(tail.max()) if tail.size else float(np.nanmax(e))
    if floor is not None:
        late = max(late, floor)
    above = np.nonzero(ok & (e > factor * late))[0] if late > 0 else np.nonzero(ok & (e > 0))[0]
    if above.size == 0:
        return None
    return float(t[min(above[-1] + 1, t.size - 1)])


def transient_window(t, envelope, floor: float | None = None) -> tuple[float, float] | None:
    """(t0, t1) of a zoom onto the transient, or None where it fills enough of the axis already.

    The transient ends at :func:`settle_time`; the window is half as long again (at least five
    samples), and is given only when the transient ends before :data:`SQUEEZED` of the axis.
    """
    t = np.asarray(t, dtype=np.float64)
    ts = settle_time(t, envelope, floor)
    if ts is None:
        return None
    span = float(t[-1] - t[0])
    if span <= 0 or (ts - t[0]) >= SQUEEZED * span:
        return None
    dt = float(np.median(np.diff(t)))
    t1 = max(t[0] + 1.5 * (ts - t[0]), t[0] + 5 * dt)
    return float(t[0]), float(min(t1, t[-1]))


def add_transient_inset(ax, t, envelope, curves: Sequence, floor: float | None = None,
                        hlines: Sequence[tuple[float, dict]] = (),
                        bounds=(0.5, 0.3, 0.47, 0.5)):
    """A zoomed inset of ``curves`` over the transient, where the transient is squeezed.

    Parameters
    ----------
    ax : matplotlib Axes
        The main axes (its y scale and limits are copied).
    t, envelope : array_like, shape (T,)
        Times (s) and the signal whose settling decides (:func:`transient_window`).
    curves : sequence of matplotlib Line2D
        The data lines of ``ax`` to redraw in the inset (same colours and styles).
    floor : float, optional
        The log axis' floor.
    hlines : sequence of (y, kwargs)
        Horizontal reference lines (a tolerance) to redraw.
    bounds : (x0, y0, w, h)
        Where the inset sits, in axes coordinates.

    Returns
    -------
    matplotlib Axes or None
        The inset (``get_label() == INSET_LABEL``), or None where none was needed.
    """
    win = transient_window(t, envelope, floor)
    if win is None:
        return None
    ins = ax.inset_axes(_free_bounds(ax, t, envelope, win, bounds))
    ins.set_label(INSET_LABEL)
    for ln in curves:
        ins.plot(ln.get_xdata(), ln.get_ydata(), color=ln.get_color(), lw=ln.get_linewidth(),
                 ls=ln.get_linestyle(), alpha=ln.get_alpha())
    for y, kw in hlines:
        ins.axhline(y, **kw)
    ins.set_yscale(ax.get_yscale())
    ins.set_ylim(ax.get_ylim())
    ins.set_xlim(*win)
    ins.tick_params(labelsize="x-small")
    ins.set_title(f"zoom: the transient, t = {win[0]:g} to {win[1]:.3g} s", fontsize="x-small")
    ins.grid(True, which="both", alpha=0.25)
    ax.indicate_inset_zoom(ins, edgecolor="0.4")
    return ins


def _free_bounds(ax, t, envelope, win, bounds):
    """``bounds`` moved up or down so that the inset sits clear of the curves after the transient.

    The curves' largest value after the window, as a fraction of the (log or linear) y axis,
    decides: the inset goes above it where there is room (below a strip kept for notes at the
    top), else below it, else where ``bounds`` says.
    """
    x0, _, w, _ = bounds
    t = np.asarray(t, dtype=np.float64)
    e = np.abs(np.asarray(envelope, dtype=np.float64))[t > win[1]]
    e = e[np.isfinite(e)]
    lo, hi = ax.get_ylim()
    if not e.size or hi <= lo:
        return bounds
    late = float(e.max())
    if ax.get_yscale() == "log":
        late = max(late, lo)
        f = (np.log10(late) - np.log10(lo)) / (np.log10(hi) - np.log10(lo))
    else:
        f = (late - lo) / (hi - lo)
    f = float(np.clip(f, 0.0, 1.0))
    top = 0.86  # the strip above is kept for notes (a bound beyond the axis)
    if top - max(f + 0.06, 0.12) >= 0.3:
        y0 = max(f + 0.06, 0.12)  # clear of the notes along the bottom
        return (x0, y0, w, min(0.52, top - y0))
    if f - 0.1 >= 0.3:
        return (x0, 0.05, w, min(0.52, f - 0.1))
    return bounds


def transient_xscale(axes, t, envelope, floor: float | None = None) -> bool:
    """Set a symmetric-log time axis on ``axes`` where the transient is squeezed; True if set.

    Linear from t[0] to one sample past it (so t = 0 is drawn), logarithmic beyond: the first
    tenth of a second and the last ten seconds each get their share of the axis.
    """
    t = np.asarray(t, dtype=np.float64)
    if transient_window(t, envelope, floor) is None:
        return False
    dt = float(np.median(np.diff(t)))
    for ax in np.ravel(axes):
        ax.set_xscale("symlog", linthresh=max(dt, 1e-12), linscale=1.0)
        ax.set_xlim(t[0], t[-1])
    return True


def coincident_groups(data, log: bool = True, lo: float | None = None) -> list[list[int]]:
    """Columns of ``data`` (T, K) whose curves coincide at the figure's resolution.

    Two curves coincide when they are within :data:`LOG_TOL_DECADES` decades of each other at
    every sample (``log=True``; values below ``lo`` count as ``lo``) or, on a linear axis, within
    :data:`LINEAR_TOL_FRACTION` of the data's range. NaN matches NaN only.

    Returns
    -------
    list of list of int
        Every group of two or more coinciding columns, each sorted, in order of first column.
    """
    a = np.asarray(data, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] < 2:
        return []
    if log:
        floor = lo if lo is not None else 1e-300
        with np.errstate(all="ignore"):
            a = np.log10(np.maximum(np.abs(a), floor))
        tol = LOG_TOL_DECADES
    else:
        finite = a[np.isfinite(a)]
        rng = float(finite.max() - finite.min()) if finite.size else 0.0
        tol = LINEAR_TOL_FRACTION * rng if rng > 0 else 0.0
    nan = ~np.isfinite(a)
    k = a.shape[1]
    seen = np.zeros(k, dtype=bool)
    groups = []
    for i in range(k):
        if seen[i]:
            continue
        grp = [i]
        for j in range(i + 1, k):
            if seen[j] or not np.array_equal(nan[:, i], nan[:, j]):
                continue
            ok = ~nan[:, i]
            if np.all(np.abs(a[ok, i] - a[ok, j]) <= tol):
                grp.append(j)
        if len(grp) > 1:
            seen[grp] = True
            groups.append(grp)
    return groups


def group_name(numbers: Sequence[int], noun: str = "followers") -> str:
    """``followers 1-3, 5`` from [1, 2, 3, 5]."""
    nums = sorted(int(n) for n in numbers)
    runs, start = [], None
    for i, n in enumerate(nums):
        if start is None:
            start = n
        if i + 1 == len(nums) or nums[i + 1] != n + 1:
            runs.append(f"{start}" if start == n else f"{start}-{n}")
            start = None
    return f"{noun} {', '.join(runs)}"


def declare_coincident(ax, lines: Sequence, groups: list[list[int]], numbers: Sequence[int],
                       noun: str = "followers", note_xy=(0.02, 0.03)) -> str | None:
    """Name the curves that lie on top of each other, in the legend and in a note on ``ax``.

    The first line of each group is relabelled ``followers 1-4 (coincide)``; the others leave the
    legend (they are still drawn, under the first). A note on the axes says which followers are
    hidden behind which curve.

    Parameters
    ----------
    lines : sequence of Line2D
        One per column of the data the groups were found in.
    groups : list of list of int
        From :func:`coincident_groups` (column indices into ``lines``).
    numbers : sequence of int
        The follower (agent) number of each column, for the labels.

    Returns
    -------
    str or None
        The note's text, or None where nothing coincides.
    """
    if not groups:
        return None
    parts = []
    for grp in groups:
        name = group_name([numbers[i] for i in grp], noun)
        # drawn last, so the top curve carries the group's label
        top = lines[grp[-1]]
        top.set_label(f"{name} (coincide)")
        for i in grp[:-1]:
            lines[i].set_label("_nolegend_")
        parts.append(name)
    text = "curves coincide (one drawn over the others): " + "; ".join(parts)
    ax.text(*note_xy, text, transform=ax.transAxes, ha="left", va="bottom", fontsize="x-small",
            color="0.3", bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.85))
    return text


def drawn_bound(res, key: str) -> tuple[float | None, str]:
    """A bound as a figure draws it: (value, "") where it applies; (None, a title note saying
    that it does not and why, in short) where its hypotheses fail (issue 28)."""
    b = res.summary["bounds"][key]
    if b["applies"]:
        return b["value"], ""
    name = "T1max (11)" if key == "T1_max" else "T2max (17)"
    if b.get("input_margin") is not None and b["input_margin"] <= 1.0 and "sign gain" in b["reason"]:
        sym = "beta" if key == "T1_max" else "kappa"
        gain = "$\\" + sym + "_{a,\\min}$"
        short = (f"{gain} = {b[sym + '_a_min']:.3g} <= r sup|{b['input']}| = "
                 f"{b['r_sup_input']:.3g}")
    else:
        short = b["reason"].split(": ")[1]
    return None, f"\n{name} = {b['value']:.3g} s not drawn: it does not apply ({short})"
