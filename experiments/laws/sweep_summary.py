"""Collect a one-parameter sweep of the law study (mismatch/, noise/) into results.csv,
results.md, dt_check.md and a figure.

Reads each point's compare_laws.json (``ti-encircle compare --laws ... --seeds K``, one folder
``<point>_<prefix><value>`` per value) and the dt/10 checks under check_dt/; reruns nothing.
Run from the repository root: ``python experiments/laws/sweep_summary.py mismatch`` (or
``noise``).
"""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import dataclass
from pathlib import Path

LAWS_DIR = Path(__file__).resolve().parent
sys.path.insert(0, str(LAWS_DIR))
from summarize import cell, fmt  # noqa: E402  (the law study's cells)


@dataclass(frozen=True)
class Sweep:
    """A sweep's folder, the prefix of its values' folders, its parameter's label, its figure."""

    here: Path
    prefix: str
    label: str
    png: str


SWEEPS = {"mismatch": ("spread", "spread of r_i = r (1 + spread x_i), x_i ~ U[-1, 1]",
                       "mismatch.png"),
          "noise": ("std", "std of the own-state noise (m, m/s, m/s^2 alike)", "noise.png")}
POINTS = (("m4", "M = 4, ring (paper)"), ("m100_ring", "M = 100, ring"),
          ("m100_ws", "M = 100, Watts-Strogatz k=4 p=0.1"))
METRICS = (("settling_time.leader_observer", "settle(16) s", ".3g"),
           ("settling_time.formation", "settle(f) s", ".3g"),
           ("final.distance_error_max", "dist err m", ".2g"),
           ("final.slot_angle_error_max_deg", "slot err deg", ".2g"),
           ("control.peak_u_norm", "peak abs u", ".3g"),
           ("control.tv_u_max", "TV(u) max", ".3g"))
CHECK = ("settling_time.leader_observer", "settling_time.formation", "final.distance_error_max",
         "control.tv_u_max")


def points(sw: Sweep, name: str):
    """(value, report) of point ``name``, by value."""
    out = []
    for d in sw.here.glob(f"{name}_{sw.prefix}*"):
        rep = json.loads((d / "compare_laws.json").read_text())
        out.append((float(d.name.split(sw.prefix)[1]), rep))
    return sorted(out, key=lambda p: p[0])


def tables(sw: Sweep, rows: list, md: list) -> None:
    for name, title in POINTS:
        pts = points(sw, name)
        if not pts:
            continue
        rep0 = pts[0][1]
        md += [f"\n**{title}** ({rep0['n_seeds']} seeds, dt = {rep0['dt']:g} s, t_final = "
               f"{rep0['t_final']:g} s, {rep0['scheme']}; median [95 % interval], success "
               "[Wilson 95 %])\n",
               f"| law | {sw.prefix} | " + " | ".join(h for _, h, _ in METRICS) + " | success |",
               "|---" * (len(METRICS) + 3) + "|"]
        for law in rep0["laws"]:
            for value, rep in pts:
                row = next(r for r in rep["table"] if r["law"] == law)
                w = row["control.success"]
                md.append(f"| {law} | {value:g} | "
                          + " | ".join(cell(row[k], f) for k, _, f in METRICS)
                          + f" | {w['successes']}/{w['n']} [{w['lo']:.2f}, {w['hi']:.2f}] |")
                flat = {"point": name, sw.prefix: value, "law": law, "n_seeds": row["n_seeds"]}
                for k, _, _ in METRICS:
                    flat.update({f"{k}.{e}": row[k][e] for e in ("median", "lo", "hi")})
                flat.update({f"success.{e}": w[e] for e in ("rate", "lo", "hi", "successes")})
                rows.append(flat)


def dt_check(sw: Sweep) -> None:
    """Each law at dt and dt/10 on the same seeds (check_dt/<point folder>/)."""
    out = ["| point | law | seed | " + " | ".join(f"{k} (dt, dt/10)" for k in CHECK) + " |",
           "|---" * (len(CHECK) + 3) + "|"]
    for fine_dir in sorted((sw.here / "check_dt").glob("*")):
        fine = json.loads((fine_dir / "compare_laws.json").read_text())
        coarse = json.loads((sw.here / fine_dir.name / "compare_laws.json").read_text())
        by_seed = {(r["law"], r["seed"]): r for r in coarse["rows"]}
        for r in fine["rows"]:
            c = by_seed[(r["law"], r["seed"])]
            cells = [f"{fmt(c.get(k), '.4g')}, {fmt(r.get(k), '.4g')}" for k in CHECK]
            out.append(f"| {fine_dir.name} | {r['law']} | {r['seed']} | " + " | ".join(cells)
                       + " |")
    (sw.here / "dt_check.md").write_text("\n".join(out) + "\n")


def figure(sw: Sweep, rows: list) -> None:
    from matplotlib.figure import Figure

    panels = (("settling_time.formation", "formation settles (s)"),
              ("final.distance_error_max", "final distance error, max (m)"),
              ("success", "formation settled (fraction of seeds)"))
    shown = [(n, t) for n, t in POINTS if any(r["point"] == n for r in rows)]
    fig = Figure(figsize=(12.0, 3.3 * len(shown)), layout="constrained")
    axes = fig.subplots(len(shown), len(panels), squeeze=False)
    for i, (name, title) in enumerate(shown):
        mine = [r for r in rows if r["point"] == name]
        for j, (key, label) in enumerate(panels):
            ax = axes[i][j]
            for law in dict.fromkeys(r["law"] for r in mine):
                pts = [r for r in mine if r["law"] == law]
                k = "success.rate" if key == "success" else f"{key}.median"
                lo_k, hi_k = ("success.lo", "success.hi") if key == "success" else (
                    f"{key}.lo", f"{key}.hi")
                ok = [r for r in pts if None not in (r[k], r[lo_k], r[hi_k])]
                if ok:
                    y = [r[k] for r in ok]
                    ax.errorbar([r[sw.prefix] for r in ok], y,
                                yerr=[[v - r[lo_k] for v, r in zip(y, ok)],
                                      [r[hi_k] - v for v, r in zip(y, ok)]],
                                marker="o", capsize=3, label=law)
            if not ax.lines:
                ax.text(0.5, 0.5, "no law settled within the horizon", ha="center",
                        va="center", transform=ax.transAxes, fontsize="small")
            if key == "final.distance_error_max":
                ax.set_yscale("log")
            ax.set_title(f"{title}: {label}", fontsize="small")
            ax.set_xlabel(sw.label, fontsize="small")
            ax.grid(alpha=0.3)
        axes[i][1].legend(fontsize="small")  # the error panel: every law has points
    fig.suptitle(f"Medians and success rates with 95 % intervals ({sw.here.name} sweep; a "
                 "missing point: never settled)")
    fig.savefig(sw.here / sw.png, dpi=110)


def main() -> None:
    if len(sys.argv) != 2 or sys.argv[1] not in SWEEPS:
        raise SystemExit(f"usage: python experiments/laws/sweep_summary.py {'|'.join(SWEEPS)}")
    sw = Sweep(LAWS_DIR / sys.argv[1], *SWEEPS[sys.argv[1]])
    rows, md = [], []
    tables(sw, rows, md)
    if not rows:
        raise SystemExit(f"no point has run yet: bash experiments/laws/{sys.argv[1]}/run.sh")
    with (sw.here / "results.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows([{k: ("" if v is None else v) for k, v in r.items()} for r in rows])
    (sw.here / "results.md").write_text("\n".join(md).lstrip() + "\n")
    if (sw.here / "check_dt").exists():
        dt_check(sw)
    figure(sw, rows)


if __name__ == "__main__":
    main()
