"""The communication study's figures, from its recorded results (nothing is rerun).

    PYTHONPATH=$PWD python experiments/communication/figures.py

reads ``results.json`` (study.py) and ``switching.npz`` (switching.py) beside this file and writes

* ``band_by_imperfection.png``: the target observer's ultimate band (median over the 64 members,
  bars 10-90 %) against noise sigma, delay tau, packet loss p and expected dropouts n, for the
  ring and the random geometric graph, beside the perfect graph's band at the same dt (explicit
  Euler's own chattering band) and 3x it (below which a band is not attributed to the
  imperfection);
* ``switching.png``: the proximity-switching run against the fixed ring: the largest target
  observer error over the followers (median over members, band 10-90 %) and the fraction of
  members in which Assumption 2.1 holds, against time.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ti_encircle.plots.run import save_figures
from ti_encircle.plots.style import context, line_colours, plain_ticks

HERE = Path(__file__).resolve().parent
MIN_RATIO = 3.0  # as fit.py
BAND_LABEL = "ultimate band over t in [1, 2] s\n(largest level error norm: m, m/s, m/s$^2$)"
AXES = (("sigma", "noise standard deviation $\\sigma$ (m, m/s, m/s$^2$ per level)", True),
        ("delay", "delay $\\tau$ (s)", True),
        ("loss", "packet-loss probability $p$", False),
        ("dropout", "expected dropped followers $n$ by t_final", False))
GRAPHS = (("ring", "ring"), ("rgg", "random geometric graph"))


def band_figure(points: list) -> Figure:
    fig = Figure(figsize=(9.0, 6.4), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    colours = dict(zip([g for g, _ in GRAPHS], line_colours(len(GRAPHS))))
    for ax, (axis, xlabel, logx) in zip(axes, AXES):
        for graph, name in GRAPHS:
            pts = sorted((p for p in points if p["graph"] == graph and p["axis"] == axis),
                         key=lambda p: p["value"])
            base = next(p for p in points if p["graph"] == graph and p["axis"] == "perfect")
            b0 = float(np.median(base["target"]["band"]))
            c = colours[graph]
            ax.axhline(b0, color=c, lw=0.8, ls=":")
            ax.axhline(MIN_RATIO * b0, color=c, lw=0.8, ls="--")
            if not pts:
                continue
            x = np.array([p["value"] for p in pts], dtype=float)
            bands = [np.asarray(p["target"]["band"]) for p in pts]
            med = np.array([np.median(b) for b in bands])
            lo = med - np.array([np.quantile(b, 0.1) for b in bands])
            hi = np.array([np.quantile(b, 0.9) for b in bands]) - med
            ax.errorbar(x, med, yerr=[lo, hi], color=c, marker="o", ms=4, lw=1.2, capsize=3,
                        label=f"{name} ({len(pts)} point{'s' if len(pts) > 1 else ''})")
        ax.set_yscale("log")
        if logx:
            ax.set_xscale("log")
        plain_ticks(ax.xaxis)
        plain_ticks(ax.yaxis)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(BAND_LABEL, fontsize=8)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize="x-small", loc="upper left")
    fig.suptitle("Target observer (9), 100 followers, 64 members per point: median band, bars 10-90 %\n"
                 "dotted: the perfect graph at the same dt (explicit Euler's chattering band); dashed: 3x it "
                 "(below: not attributed to the imperfection); no power law fitted (2-3 points per axis)",
                 fontsize="small")
    return fig


def switching_figure(z) -> Figure:
    t = z["t"]
    fig = Figure(figsize=(8.0, 5.6), layout="constrained")
    ax, ax_c = fig.subplots(2, 1, sharex=True, height_ratios=(2.2, 1))
    for key, name, c in (("e_switching", "proximity switching (radius 4 m, rebuilt every 10 ms)", "#0072B2"),
                         ("e_fixed", "fixed ring", "#D55E00")):
        e = np.asarray(z[key])
        ax.fill_between(t, np.quantile(e, 0.1, axis=0), np.quantile(e, 0.9, axis=0), color=c, alpha=0.2, lw=0)
        ax.plot(t, np.median(e, axis=0), color=c, lw=1.4, label=f"{name}: median over members")
    ax.axhline(1e-2, color="0.15", ls="-.", lw=1.0, label="tol = 0.01")
    ax.set_yscale("log")
    ax.set_ylabel("largest target-observer error\nover followers (m, m/s, m/s$^2$:\nthe largest level)",
                  fontsize=8)
    ax.set_title("Switching graph against the fixed ring, 64 members (bands 10-90 %)", fontsize="medium")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize="x-small", loc="upper right")
    conn = np.asarray(z["connected"], dtype=float)
    ax_c.plot(t, conn.mean(axis=0), color="#0072B2", lw=1.3, label="Assumption 2.1 holds (switching)")
    ax_c.plot(t, (np.asarray(z["cut_off"]) == 0).mean(axis=0), color="#009E73", lw=1.0, ls="--",
              label="no follower cut off from the leader")
    ax_c.set_ylim(-0.03, 1.03)
    ax_c.set_ylabel("fraction of members")
    ax_c.set_xlabel("$t$ (s)")
    ax_c.grid(True, alpha=0.25)
    ax_c.legend(fontsize="x-small", loc="upper left")
    return fig


def main() -> int:
    points = json.loads((HERE / "results.json").read_text())["points"]
    with context():
        figs = {"band_by_imperfection": band_figure(points),
                "switching": switching_figure(np.load(HERE / "switching.npz"))}
    for p in save_figures(figs, HERE):
        print(p.relative_to(HERE.parent.parent))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
