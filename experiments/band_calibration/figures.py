"""The band calibration's figure, from the recorded ``bands.json`` (nothing is rerun).

    PYTHONPATH=$PWD python experiments/band_calibration/figures.py

writes ``band_measured_vs_estimated.png`` beside this file: every measured chattering band (target
and leader observer, 72 runs) against the estimate ``ti_encircle.problem.scheme_choice.chattering_band``
that ``scheme: auto`` compares with tol / 10, coloured by dt, with the line measured = estimated,
the factors 1/4 and 4 about it, and the 0.1 below which the estimate is calibrated (README.md).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ti_encircle.config import load_config
from ti_encircle.plots.run import save_figures
from ti_encircle.plots.style import context
from ti_encircle.problem.scheme_choice import chattering_band
from ti_encircle.topology import build_topology

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def estimates(rows: list) -> list:
    """(dt, observer, measured, estimated) per band, the estimate as fit.py computes it."""
    out = []
    for r in rows:
        g = r["gains"] if r["gains"] == "paper" else float(r["gains"])
        ov = {"followers.count": r["m"], "followers.p0": None,
              "followers.init": {"distribution": "uniform_box", "box": [[-5, 5], [-5, 5]], "seed": 0},
              "topology.kind": r["kind"], "topology.pinned": [1],
              "observers.target.alpha": g, "observers.target.beta": g,
              "observers.leader.gamma": g, "observers.leader.kappa": g,
              "integration.dt": r["dt"], "integration.t_final": 1.0, "integration.record_interval": 1}
        cfg = load_config(ROOT / "configs" / "paper.yaml", ov)
        est = chattering_band(cfg, build_topology(cfg))
        for w in ("target", "leader"):
            out.append((r["dt"], w, r[f"band_{w}"], est[f"{w}_observer"]))
    return out


def figure(points: list) -> Figure:
    fig = Figure(figsize=(6.4, 5.2), layout="constrained")
    ax = fig.add_subplot()
    for dt, colour in ((1e-3, "#0072B2"), (1e-4, "#D55E00")):
        for w, marker in (("target", "o"), ("leader", "^")):
            sel = [(e, m) for d, ww, m, e in points if d == dt and ww == w]
            if sel:
                e, m = zip(*sel)
                ax.scatter(e, m, s=16, marker=marker, color=colour, alpha=0.8,
                           label=f"{w} observer, dt = {dt:g} s")
    allv = np.array([[p[2], p[3]] for p in points])
    lo, hi = allv.min() / 2, allv.max() * 2
    xs = np.geomspace(lo, hi, 10)
    ax.plot(xs, xs, color="0.2", lw=1.0, label="measured = estimated")
    for f in (0.25, 4.0):
        ax.plot(xs, f * xs, color="0.5", lw=0.8, ls="--", label="factor 1/4 and 4" if f == 4.0 else None)
    ax.axhline(0.1, color="0.4", lw=0.8, ls=":", label="0.1: calibrated below")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("estimated band, scheme_choice.chattering_band\n(largest level error norm: m, m/s, m/s$^2$)")
    ax.set_ylabel("measured band, last quarter of the run\n(largest level error norm: m, m/s, m/s$^2$)")
    ax.set_title(f"Explicit Euler's chattering band: {len(points)} bands of 72 runs", fontsize="medium")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize="x-small", loc="upper left")
    return fig


def main() -> int:
    rows = json.loads((HERE / "bands.json").read_text())
    with context():
        figs = {"band_measured_vs_estimated": figure(estimates(rows))}
    for p in save_figures(figs, HERE):
        print(p.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
