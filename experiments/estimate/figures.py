"""The time estimate's figure, from the recorded measurement (nothing is rerun).

    PYTHONPATH=$PWD python experiments/estimate/figures.py

reads ``measured.json`` beside this file (written by ``measure.py``) and writes
``estimate_vs_measured.png``: per case, the estimated wall time against the measured one on log
axes, with the diagonal and the factor-2 band the estimate is meant to stay inside, and the ratio
estimate / measured per case beside it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ti_encircle.plots.files import save_figures
from ti_encircle.plots.style import context, plain_ticks

HERE = Path(__file__).resolve().parent


def figure(rows: list[dict]) -> Figure:
    """Estimated against measured wall time (s), and the ratio per case."""
    est = np.array([r["estimate"]["total_s"] for r in rows])
    meas = np.array([r["measured"]["wall_s"] for r in rows])
    names = [r["name"] for r in rows]
    with context():
        fig = Figure(figsize=(7.16, 3.4), layout="constrained")
        ax, bx = fig.subplots(1, 2, width_ratios=(1, 1.3))
        lo, hi = 0.5 * min(est.min(), meas.min()), 2.0 * max(est.max(), meas.max())
        grid = np.geomspace(lo, hi, 50)
        ax.fill_between(grid, grid / 2, grid * 2, color="0.9", label="within a factor 2")
        ax.plot(grid, grid, c="0.4", lw=0.8, label="estimate = measured")
        ax.scatter(meas, est, s=14, zorder=3)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_xlabel("measured wall time of ti-encircle run (s)")
        ax.set_ylabel("estimated wall time (s)")
        ax.legend(fontsize="small", loc="upper left")
        plain_ticks(ax.xaxis)
        plain_ticks(ax.yaxis)
        y = np.arange(len(rows))
        bx.barh(y, est / meas, height=0.6)
        for v in (0.5, 1.0, 2.0):
            bx.axvline(v, c="0.4" if v == 1.0 else "0.7", lw=0.8, ls="-" if v == 1.0 else "--")
        bx.set_yticks(y, names, fontsize="small")
        bx.invert_yaxis()
        bx.set_xscale("log")
        bx.set_xlim(0.25, 4.0)
        bx.set_xlabel("estimate / measured (dashed: factor 2)")
        plain_ticks(bx.xaxis, [0.25, 0.5, 1, 2, 4])
    return fig


def main() -> None:
    rows = json.loads((HERE / "measured.json").read_text())["rows"]
    for path in save_figures({"estimate_vs_measured": figure(rows)}, HERE):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
