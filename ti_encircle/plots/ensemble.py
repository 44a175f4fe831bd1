"""The figures of an ensemble (:class:`~ti_encircle.results.ensemble.EnsembleResult`): the spread of the
observer errors over members, histograms of the settling times beside the bounds (11) / (17), and,
where the members start with drawn observer errors, settling time against that error (the
fixed-time property). matplotlib is imported inside the functions.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ensemble_figures", "ENSEMBLE_ERROR_LABEL"]

#: The y label of the ensemble's error panels: each member's worst follower, the largest of the
#: three levels' norms (so m, m/s or m/s^2, whichever level is largest).
ENSEMBLE_ERROR_LABEL = ("worst follower's error\n$\\max(\\|e_p\\|, \\|e_v\\|, \\|e_a\\|)$\n"
                        "(m, m/s, m/s$^2$: the largest level)")


def ensemble_figures(res) -> dict:
    """Figures of the spread over members: observer errors (median and min-max band of each
    member's worst follower) and histograms of the settling times beside the bounds.

    Parameters
    ----------
    res : EnsembleResult
        Its ``t`` (R,), ``target_obs_error``, ``leader_obs_error`` (B, R, M), ``t1_max``,
        ``t2_max``, ``size``, ``config``, ``problem`` and ``member_settling``.

    Returns
    -------
    dict of str to matplotlib Figure
    """
    from .style import context

    with context():
        return _figures(res)


def _figures(res) -> dict:
    from matplotlib.figure import Figure

    from .style import TOL_COLOUR, log_limits

    from .annotate import add_transient_inset
    figs = {}
    # issue 28: a bound whose hypotheses fail on the run is named, not drawn (ti_encircle.problem.bound_checks)
    held = {v: ((getattr(res, "summary", None) or {}).get("bounds") or {}).get(k, {}).get("applies", True)
            for k, v in (("T1_max", res.t1_max), ("T2_max", res.t2_max))}
    fig = Figure(figsize=(8, 6.5), layout="constrained")
    label = getattr(res, "scheme_label", None)
    if label:
        fig.suptitle(label, fontsize="small")  # what the scheme is (issue 27)
    for k, (arr, name, bound) in enumerate(((res.target_obs_error, "target observer (9)", res.t1_max),
                                            (res.leader_obs_error, "leader observer (16)", res.t2_max))):
        ax = fig.add_subplot(2, 1, k + 1)
        tol = res.config.metrics.settle_tol
        raw = arr.max(axis=2)  # (B, R): each member's worst follower
        lo, hi = log_limits(raw, extra=(tol, tol / 100.0))
        worst = np.clip(raw, lo, None)  # zeros drawn on the axis floor
        ax.fill_between(res.t, worst.min(axis=0), worst.max(axis=0), alpha=0.3,
                        label="min-max over members")
        (med,) = ax.plot(res.t, np.median(worst, axis=0), label="median member")
        tol_kw = dict(ls="-.", c=TOL_COLOUR)
        ax.axhline(tol, label=f"settle tol {tol:g}", **tol_kw)
        if np.any(raw[np.isfinite(raw)] < lo):  # the floor holds data: say what it is
            ax.axhline(lo, ls=":", c="0.35", lw=1.0,
                       label=f"axis floor {lo:.0e}: smaller values and exact zeros drawn here")
        ax.set_yscale("log")
        ax.set_ylim(lo, hi)
        ax.set_ylabel(ENSEMBLE_ERROR_LABEL, fontsize=8)
        ax.set_title(f"{name}, {res.size} members (fixed-time bound {bound:.3g} s"
                     + ("" if held[bound] else ": does not apply, see bounds in summary.json") + ")", fontsize=9)
        ax.legend(fontsize=8, loc="upper right")
        add_transient_inset(ax, res.t, worst.max(axis=0), [med], floor=lo, hlines=[(tol, tol_kw)],
                            bounds=(0.45, 0.22, 0.3, 0.5))
    ax.set_xlabel("t (s)")
    figs["ensemble_observer_errors"] = fig
    fig = Figure(figsize=(8, 3.5), layout="constrained")
    for k, which in enumerate(("target_observer", "leader_observer")):
        ax = fig.add_subplot(1, 2, k + 1)
        vals = [v for v in res.member_settling(which) if v is not None]
        if vals:
            ax.hist(vals, bins=min(30, max(5, len(vals) // 10)))
            bound = res.t1_max if which == "target_observer" else res.t2_max
            if held[bound] and bound <= 1.5 * max(vals):  # only where it does not squash the bars
                ax.axvline(bound, ls="--", c="0.3", label=f"bound {bound:.3g} s")
                ax.legend(fontsize=8)
        ax.set_xlabel(f"{which.replace('_', ' ')} settling time (s)")
        ax.set_ylabel("members")
        ax.set_title(f"{len(vals)}/{res.size} settled", fontsize=9)
    figs["ensemble_settling"] = fig
    if "observer_error" in res.problem.extra:  # the fixed-time property: settling vs error
        err = res.problem.extra["observer_error"]
        fig = Figure(figsize=(7, 4), layout="constrained")
        ax = fig.add_subplot()
        shown = []  # the members drawn: settled, at a time a log axis can hold (> 0)
        for which, bound, colour in (("target_observer", res.t1_max, "C0"),
                                     ("leader_observer", res.t2_max, "C1")):
            st = np.array([np.nan if v is None else v for v in res.member_settling(which)])
            ok = np.isfinite(st) & (st > 0.0)
            if ok.any():
                ax.scatter(np.asarray(err)[ok], st[ok], s=6, c=colour,
                           label=f"{which.replace('_', ' ')} ({int(ok.sum())}/{res.size})")
            shown.append(int(ok.sum()))
            if held[bound]:
                ax.axhline(bound, c=colour, ls="--", lw=1, label=f"bound {bound:.3g} s")
        ax.set_xscale("log")
        if any(shown) or ax.get_lines():
            ax.set_yscale("log")
        if not any(shown):  # say so, rather than an empty log axis (which cannot be drawn)
            ax.text(0.5, 0.5, "no member's observers settled within the horizon",
                    transform=ax.transAxes, ha="center", va="center", fontsize=9)
        ax.set_xlabel("initial observer error (m)")
        ax.set_ylabel("settling time (s)")
        unsettled = [w.replace("_", " ") for w, n in zip(("target_observer", "leader_observer"), shown)
                     if n == 0]
        ax.set_title(f"settling time against initial observer error, {res.size} members"
                     + (f"; none settled: {', '.join(unsettled)}" if unsettled else ""), fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        figs["ensemble_settling_vs_error"] = fig
    return figs
