"""The ring-of-500 comparison's figure, from the recorded ``accuracy.json`` (nothing is rerun).

    PYTHONPATH=$PWD python experiments/implicit_vs_explicit_ring500/figures.py

writes ``error_against_wall_time.png`` beside this file: the observers' error at 1 s against the
run's wall time, explicit Euler at dt = 1e-3 ... 1e-6 (its error is its chattering band) and the
implicit scheme at dt = 1e-2, whose error is exactly 0 and is drawn on the axis floor, marked.
"""

from __future__ import annotations

import json
from pathlib import Path

from matplotlib.figure import Figure

from ti_encircle.plots.run import save_figures
from ti_encircle.plots.style import context

HERE = Path(__file__).resolve().parent
FLOOR = 1e-5


def figure(data: dict) -> Figure:
    rows = data["rows"]
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    exp = sorted((r for r in rows if r["scheme"] == "explicit"), key=lambda r: r["wall_s"])
    ax.plot([r["wall_s"] for r in exp], [r["final_error"] for r in exp], "o-", color="#D55E00",
            label="explicit Euler (error = its chattering band)")
    for r in exp:
        ax.annotate(f"dt = {r['dt']:g} s", (r["wall_s"], r["final_error"]), textcoords="offset points",
                    xytext=(6, 4), fontsize="x-small")
    for r in rows:
        if r["scheme"] == "implicit":
            y = max(r["final_error"], FLOOR)
            ax.plot([r["wall_s"]], [y], "s", color="#0072B2", ms=7,
                    label=f"implicit, dt = {r['dt']:g} s: error exactly 0 (drawn on the axis floor)")
    ax.axhline(data["tol"], color="0.15", ls="-.", lw=1.0, label=f"target accuracy {data['tol']:g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(FLOOR, 1.0)
    ax.set_xlabel("wall time of the run (s, 2-core machine)")
    ax.set_ylabel("largest observer error at t = 1 s\n(largest level norm: m, m/s, m/s$^2$)")
    ax.set_title(f"Ring of {data['n_followers']} followers: accuracy against cost "
                 f"(explicit / implicit to {data['tol']:g}: {data['explicit_over_implicit']:.0f}x)",
                 fontsize="medium")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize="x-small", loc="lower left")
    return fig


def main() -> int:
    data = json.loads((HERE / "accuracy.json").read_text())
    with context():
        figs = {"error_against_wall_time": figure(data)}
    for p in save_figures(figs, HERE):
        print(p.relative_to(HERE.parent.parent))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
