"""The precision study's figure, from the recorded ``precision.json`` (nothing is rerun).

    PYTHONPATH=$PWD python experiments/precision/figures.py

writes ``f32_against_f64.png`` beside this file: per case, the observers' explicit chattering band
and the settling times of both observers and the formation, f64 beside f32 ("never": drawn at
the horizon, hatched).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ti_encircle.plots.run import save_figures
from ti_encircle.plots.style import context

HERE = Path(__file__).resolve().parent
COLOURS = {"f64": "#0072B2", "f32": "#D55E00"}


def _horizon(name: str) -> float:
    return 20.0 if "(20 s)" in name else 30.0


def figure(cases: dict) -> Figure:
    names = list(cases)
    x = np.arange(len(names))
    fig = Figure(figsize=(10.0, 7.2), layout="constrained")
    ax_b, ax_s = fig.subplots(2, 1)
    for k, (prec, off) in enumerate((("f64", -0.2), ("f32", 0.2))):
        for key, hatch, sh in (("band_target_obs", None, -0.09), ("band_leader_obs", "..", 0.09)):
            vals = [cases[n][prec][key] for n in names]
            ax_b.bar(x + off + sh, vals, 0.18, color=COLOURS[prec], hatch=hatch, edgecolor="white",
                     label=f"{prec}, {'target' if 'target' in key else 'leader'} observer")
    ax_b.set_yscale("log")
    ax_b.set_ylim(top=1e3)  # room for the legend
    ax_b.set_ylabel("explicit Euler's band, last part of the run\n(largest level norm: m, m/s, m/s$^2$)",
                    fontsize=8)
    ax_b.set_xticks(x, [""] * len(names))
    ax_b.legend(fontsize="x-small", ncol=4, loc="upper left")
    ax_b.grid(True, axis="y", which="both", alpha=0.25)
    width = 0.12
    handles = []
    for k, prec in enumerate(("f64", "f32")):
        for j, (which, alpha) in enumerate((("target_observer", 1.0), ("leader_observer", 0.7),
                                            ("formation", 0.4))):
            pos = x + (k * 3 + j - 2.5) * width
            for xi, n in zip(pos, names):
                v = cases[n][prec]["settling_time"][which]
                never = v is None
                ax_s.bar(xi, _horizon(n) if never else v, width, color=COLOURS[prec],
                         alpha=0.2 if never else alpha, hatch="//" if never else None,
                         edgecolor=COLOURS[prec], lw=0.5)
            handles.append(Patch(color=COLOURS[prec], alpha=alpha, label=f"{prec}: {which.replace('_', ' ')}"))
    handles.append(Patch(facecolor="white", edgecolor="0.3", hatch="//", label="never (drawn at the horizon)"))
    ax_s.set_yscale("log")
    ax_s.set_ylim(top=200.0)  # room for the legend
    ax_s.set_ylabel("settling time (s)")
    ax_s.set_xticks(x, names, rotation=15, ha="right", fontsize="x-small")
    ax_s.legend(handles=handles, fontsize="x-small", ncol=4, loc="upper left")
    ax_s.grid(True, axis="y", which="both", alpha=0.25)
    fig.suptitle("integration.precision f32 against f64 (explicit Euler)", fontsize="medium")
    return fig


def main() -> int:
    cases = json.loads((HERE / "precision.json").read_text())["cases"]
    with context():
        figs = {"f32_against_f64": figure(cases)}
    for p in save_figures(figs, HERE):
        print(p.relative_to(HERE.parent.parent))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
