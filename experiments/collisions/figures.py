"""The collision study's figures, from its recorded sweep rows (nothing is rerun).

    PYTHONPATH=$PWD python experiments/collisions/figures.py

reads ``study/results.json`` and ``study_1000/results.json`` (M = 4 ... 1,000 at dt = 10 ms) and
``study_dt/results.json`` (M = 100 at dt = 1 ms) beside this file and writes

* ``collisions_against_m.png``: time in collision (collision steps x dt), the closest approach
  and the final distance error against M, for l = 2 m and 0.4 m slots, without and with
  avoidance, beside the vehicle diameter (two radii: closer is a collision) and the slot spacing
  of the l = 2 m ring (2 l sin(pi / N): closer than two radii from M = 62 on, so those agents
  overlap on their slots);
* ``dt_check.png``: the same metrics at M = 100 at dt = 10 ms and 1 ms side by side.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ti_encircle.plots.run import save_figures
from ti_encircle.plots.style import context, line_colours, plain_ticks

HERE = Path(__file__).resolve().parent
RADIUS = 0.1  # vehicle.radius of study.yaml (m)


def rows(name: str) -> list:
    return [r for r in json.loads((HERE / name / "results.json").read_text())["rows"] if r["status"] == "ok"]


def case(r) -> str:
    l_txt = "0.4 m slots" if isinstance(r["controller.l"], dict) else f"l = {r['controller.l']:g} m"
    return f"{l_txt}, {'with' if r.get('safety') else 'no'} avoidance"


def dt(r) -> float:
    return r["final_time"] / r["n_steps"]


METRICS = (("time in collision (s)", lambda r: r["collisions.steps"] * dt(r), False),
           ("closest approach (m)", lambda r: r["collisions.min_distance"], True),
           ("final distance error (m)", lambda r: r["final.distance_error_max"], True))


def against_m(data: list) -> Figure:
    fig = Figure(figsize=(11.0, 3.9), layout="constrained")
    axes = fig.subplots(1, 3)
    labels = sorted({case(r) for r in data})
    for colour, lab in zip(line_colours(len(labels)), labels):
        grp = sorted((r for r in data if case(r) == lab), key=lambda r: r["followers.count"])
        m = [r["followers.count"] for r in grp]
        for ax, (ylabel, f, logy) in zip(axes, METRICS):
            ax.plot(m, [max(f(r), 1e-6) if logy else f(r) for r in grp], marker="o", color=colour, ms=4, lw=1.2,
                    ls="-" if "no avoidance" in lab else "--", label=lab)
    ms = np.geomspace(4, 1000, 100)
    axes[1].axhline(2 * RADIUS, color="0.2", lw=1.0, ls="-.", label="two vehicle radii (0.2 m)")
    axes[1].plot(ms, 2 * 2.0 * np.sin(np.pi / (ms + 1)), color="0.5", lw=0.9, ls=":",
                 label="slot spacing of the l = 2 m ring")
    for ax, (ylabel, _, logy) in zip(axes, METRICS):
        ax.set_xscale("log")
        if logy:
            ax.set_yscale("log")
        ax.set_xlabel("followers M")
        ax.set_ylabel(ylabel)
        plain_ticks(ax.xaxis, [4, 20, 100, 300, 1000])
        ax.grid(True, which="both", alpha=0.25)
    axes[0].axhline(40.0, color="0.4", lw=0.8, ls=":")
    axes[0].set_title("40 s horizon (dotted): every step in collision", fontsize="small")
    axes[1].legend(fontsize="x-small", loc="lower left")
    axes[1].set_title("at l = 2 m slots are closer than two radii from M = 62", fontsize="small")
    axes[2].set_title("formation tolerance 0.05 m", fontsize="small")
    axes[2].axhline(0.05, color="0.15", lw=0.9, ls="-.")
    fig.suptitle("Collisions against M (implicit scheme, dt = 10 ms, vehicle radius 0.1 m, avoidance "
                 "radius 0.35 m); l = 2 m: 1.3 cm slot spacing at M = 1,000", fontsize="medium")
    return fig


def dt_check(coarse: list, fine: list) -> Figure:
    fig = Figure(figsize=(11.0, 3.6), layout="constrained")
    axes = fig.subplots(1, 3)
    coarse = [r for r in coarse if r["followers.count"] == 100]
    labels = sorted({case(r) for r in fine})
    x = np.arange(len(labels))
    for ax, (ylabel, f, logy) in zip(axes, METRICS):
        for k, (rs, name, c) in enumerate(((coarse, "dt = 10 ms", "#0072B2"), (fine, "dt = 1 ms", "#D55E00"))):
            vals = [f(next(r for r in rs if case(r) == lab)) for lab in labels]
            ax.bar(x + (k - 0.5) * 0.38, vals, 0.38, color=c, label=name)
        if logy:
            ax.set_yscale("log")
        ax.set_xticks(x, labels, rotation=20, ha="right", fontsize="x-small")
        ax.set_ylabel(ylabel)
        ax.grid(True, axis="y", which="both", alpha=0.25)
    axes[0].legend(fontsize="x-small")
    fig.suptitle("Does it depend on dt? M = 100 at 10 ms and 1 ms", fontsize="medium")
    return fig


def main() -> int:
    data = rows("study") + rows("study_1000")
    with context():
        figs = {"collisions_against_m": against_m(data), "dt_check": dt_check(rows("study"), rows("study_dt"))}
    for p in save_figures(figs, HERE):
        print(p.relative_to(HERE.parent.parent))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
