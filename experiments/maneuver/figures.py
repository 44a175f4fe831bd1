"""The maneuver study's figures, from its recorded ``study.json`` (nothing is rerun).

    PYTHONPATH=$PWD python experiments/maneuver/figures.py

writes beside this file

* ``errors_against_margin.png``: for the sinusoidal and the circling target, the largest target
  and leader observer errors over the second half of the run against the derived margin of that
  observer (docs/maneuver.md, section 2), beside explicit Euler's chattering band at the study's
  step (the errors cannot fall below it: the study runs explicit Euler, see README.md) and the
  tolerance;
* ``settling_against_margin.png``: the settling times of the two observers and the formation
  against the margin, "never" drawn at t_final (crosses);
* ``rotation.png``: the rotating ring: settling times and final formation errors against omega,
  with the leader observer's margin (16) on a second axis.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ti_encircle.plots.run import save_figures
from ti_encircle.plots.style import LEADER_COLOUR, context, plain_ticks

HERE = Path(__file__).resolve().parent
T_FINAL = 40.0
TOL = 1e-2
BAND = 4e-3  # explicit Euler's band of the target observer at dt = 1e-4 (README.md, study.md)
ERR_LABEL = "largest error over the second half\n(largest level norm: m, m/s, m/s$^2$)"
OBS = (("target_observer", "target observer (9)", "#0072B2"),
       ("leader_observer", "leader observer (16)", LEADER_COLOUR))


def _margin_axis(ax):
    ax.set_xscale("log")
    ax.axvline(1.0, color="0.4", lw=0.9, ls=":")
    ax.set_xlabel("derived margin (< 1: no guarantee)")
    plain_ticks(ax.xaxis)
    ax.grid(True, which="both", alpha=0.25)


def errors_figure(data: dict) -> Figure:
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    for ax, series in zip(fig.subplots(1, 2, sharey=True), ("sinusoid", "circle")):
        for key, name, c in OBS:
            rows = data[series]
            x = [r[f"margin_{key}"] for r in rows]
            y = [r[f"{key.split('_')[0]}_obs_error_late_max"] for r in rows]
            ax.plot(x, y, "o-", color=c, ms=4, label=name)
        ax.axhline(TOL, color="0.15", ls="-.", lw=1.0, label=f"tol = {TOL:g}")
        ax.axhline(BAND, color="0.5", ls="--", lw=0.9, label=f"explicit Euler's band ~{BAND:g} (dt = 1e-4)")
        ax.set_yscale("log")
        _margin_axis(ax)
        ax.set_title(f"{series} target", fontsize="medium")
        ax.legend(fontsize="x-small", loc="upper right")
    fig.axes[0].set_ylabel(ERR_LABEL, fontsize=8)
    fig.suptitle("Observer errors against the derived margins (paper scenario, explicit Euler, 40 s)",
                 fontsize="medium")
    return fig


def _settle(ax, x, rows, key, colour, name, marker="o"):
    st = [r["settling_time"][key] for r in rows]
    y = [T_FINAL if v is None else v for v in st]
    ax.plot(x, y, marker=marker, color=colour, ms=4, lw=1.2, label=name)
    never = [(a, T_FINAL) for a, v in zip(x, st) if v is None]
    if never:
        ax.plot(*zip(*never), "x", color=colour, ms=9, mew=1.6)


def settling_figure(data: dict) -> Figure:
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    for ax, series in zip(fig.subplots(1, 2, sharey=True), ("sinusoid", "circle")):
        rows = data[series]
        for key, name, c in OBS:
            _settle(ax, [r[f"margin_{key}"] for r in rows], rows, key, c, f"{name}, against its margin")
        _settle(ax, [r["margin_leader_observer"] for r in rows], rows, "formation", "#009E73",
                "formation, against the leader observer's margin", marker="s")
        ax.axhline(T_FINAL, color="0.4", lw=0.8, ls=":")
        _margin_axis(ax)
        ax.set_title(f"{series} target", fontsize="medium")
        ax.legend(fontsize="x-small", loc="center left")
    fig.axes[0].set_ylabel("settling time (s); x: never, drawn at t_final = 40 s")
    fig.suptitle("Settling times against the derived margins", fontsize="medium")
    return fig


def rotation_figure(data: dict) -> Figure:
    rows = data["rotation"]
    w = [r["omega"] for r in rows]
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    ax_s, ax_e = fig.subplots(1, 2)
    for key, name, c in (*OBS, ("formation", "formation", "#009E73")):
        _settle(ax_s, w, rows, key, c, name)
    ax_s.axhline(T_FINAL, color="0.4", lw=0.8, ls=":")
    ax_s.axvline(0.209, color="0.4", lw=0.9, ls="--", label="bound of docs/maneuver.md 3.4 (0.209 rad/s)")
    ax_s.set_xlabel("ring's rotation rate $\\omega$ (rad/s)")
    ax_s.set_ylabel("settling time (s); x: never (drawn at 40 s)")
    ax_s.legend(fontsize="x-small", loc="upper left")
    ax_s.grid(True, alpha=0.25)
    ax_e.plot(w, [r["distance_error_final"] for r in rows], "o-", color="#0072B2", ms=4,
              label="distance error at t_final (m)")
    ax_e.set_yscale("log")
    ax_e.set_xlabel("ring's rotation rate $\\omega$ (rad/s)")
    ax_e.set_ylabel("final distance error (m)")
    ax_e.grid(True, which="both", alpha=0.25)
    ax_m = ax_e.twinx()
    m = np.array([r["margin_leader_observer"] for r in rows], dtype=float)
    ok = np.isfinite(m)
    ax_m.plot(np.array(w)[ok], m[ok], "s--", color=LEADER_COLOUR, ms=4, label="leader observer's margin (16)")
    ax_m.axhline(1.0, color=LEADER_COLOUR, lw=0.8, ls=":")
    ax_m.set_yscale("log")
    ax_m.set_ylabel("margin (16) (infinite at omega = 0: not drawn)")
    h1, l1 = ax_e.get_legend_handles_labels()
    h2, l2 = ax_m.get_legend_handles_labels()
    ax_e.legend(h1 + h2, l1 + l2, fontsize="x-small", loc="upper left")
    fig.suptitle("Rotating ring (no target input)", fontsize="medium")
    return fig


def main() -> int:
    data = json.loads((HERE / "study.json").read_text())
    with context():
        figs = {"errors_against_margin": errors_figure(data),
                "settling_against_margin": settling_figure(data),
                "rotation": rotation_figure(data)}
    for p in save_figures(figs, HERE):
        print(p.relative_to(HERE.parent.parent))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
