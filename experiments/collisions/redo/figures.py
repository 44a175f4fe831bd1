"""Figures and the table of the redone collisions study (run_study.py's rows.jsonl).

    PYTHONPATH=$PWD python experiments/collisions/redo/figures.py experiments/collisions/redo

``closest.png`` (every member's closest approach per variant, 2 radii marked), ``settling.png``
(every member's formation settling time per variant; twice the median no-avoidance settling time
of the same M marked) and ``results.md``. Nothing is rerun.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

RADIUS = 0.1


def _rows(folder: Path) -> list[dict]:
    return [json.loads(x) for x in (folder / "rows.jsonl").read_text().splitlines()]


def _label(r) -> str:
    return f"{r['safety']}\n{r['slots']}"


def _strip(ax, rows, values, ylabel, log=False):
    for k, (r, v) in enumerate(zip(rows, values)):
        v = [x for x in v if x is not None and math.isfinite(x)]
        if v:
            ax.plot(k + np.linspace(-0.25, 0.25, len(v)), v, ".", ms=3, c=f"C{k % 10}")
            ax.plot([k - 0.3, k + 0.3], [np.median(v)] * 2, "k-", lw=1.5)
    ax.set_xticks(range(len(rows)), [_label(r) for r in rows], fontsize=7)
    ax.set_ylabel(ylabel)
    if log:
        ax.set_yscale("log")


def closest_figure(rows, out: Path) -> None:
    sizes = sorted({r["m"] for r in rows})
    fig = Figure(figsize=(4.5 * len(sizes), 3.6), layout="constrained")
    for k, m in enumerate(sizes):
        ax = fig.add_subplot(1, len(sizes), k + 1)
        rs = [r for r in rows if r["m"] == m]
        _strip(ax, rs, [[x["closest"] for x in r["members"]] for r in rs], "closest approach (m)", log=True)
        ax.axhline(2 * RADIUS, c="C3", ls="--", lw=1, label="2 radii (contact)")
        ax.set_title(f"M = {m}, {rs[0]['seeds']} seeds", fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle("Closest approach over the run, every member (bar: median)", fontsize=10)
    fig.savefig(out / "closest.png", dpi=120)


def settling_figure(rows, out: Path) -> None:
    sizes = sorted({r["m"] for r in rows})
    fig = Figure(figsize=(4.5 * len(sizes), 3.6), layout="constrained")
    for k, m in enumerate(sizes):
        ax = fig.add_subplot(1, len(sizes), k + 1)
        rs = [r for r in rows if r["m"] == m]
        _strip(ax, rs, [[x["settling"].get("formation") for x in r["members"]] for r in rs],
               "formation settled at (s)")
        ref = _reference(rows, m)
        if ref is not None:
            ax.axhline(2 * ref, c="0.3", ls=":", lw=1, label=f"2 x median without avoidance ({2 * ref:.3g} s)")
            ax.legend(fontsize=7)
        ax.set_title(f"M = {m} (unsettled members not drawn)", fontsize=9)
    fig.suptitle("Formation settling time, every member (bar: median)", fontsize=10)
    fig.savefig(out / "settling.png", dpi=120)


def _reference(rows, m):
    """The median formation settling time of the no-avoidance runs at M (both slot rules)."""
    v = [x["settling"].get("formation") for r in rows if r["m"] == m and r["safety"] == "none"
         for x in r["members"]]
    v = [x for x in v if x is not None]
    return float(np.median(v)) if v else None


def table(rows) -> str:
    out = ["| M | safety | slots | seeds | collision-free | closest (min / median, m) | formation settled | within 2x no-avoidance median | median settling (s) | deadlocked members | infeasible steps (% of steps, max member) | wall (s) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mem = r["members"]
        cl = [x["closest"] for x in mem if x["closest"] is not None]
        form = [x["settling"].get("formation") for x in mem]
        ref = _reference(rows, r["m"])
        within = sum(f is not None and ref is not None and f <= 2 * ref for f in form)
        fs = [f for f in form if f is not None]
        inf = [x["infeasible_steps"] for x in mem if x["infeasible_steps"] is not None]
        out.append(
            f"| {r['m']} | {r['safety']} | {r['slots']} | {len(mem)} | "
            f"{sum(x['collision_steps'] == 0 for x in mem)}/{len(mem)} | "
            f"{min(cl) if cl else float('nan'):.3g} / {np.median(cl) if cl else float('nan'):.3g} | "
            f"{len(fs)}/{len(mem)} | {within}/{len(mem)} | {np.median(fs) if fs else float('nan'):.3g} | "
            f"{sum(x['deadlocked'] > 0 for x in mem)} | "
            f"{(100 * max(inf) / r['n_steps']) if inf else float('nan'):.3g} | {r['wall_s']:.0f} |")
    return "\n".join(out) + "\n"


def main() -> None:
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "experiments/collisions/redo")
    rows = _rows(folder)
    closest_figure(rows, folder)
    settling_figure(rows, folder)
    (folder / "results.md").write_text(table(rows))
    print(f"{len(rows)} cases: wrote closest.png, settling.png, results.md")


if __name__ == "__main__":
    main()
