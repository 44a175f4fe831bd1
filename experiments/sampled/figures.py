"""Figures and the table of the sampled-exchange study (run_study.py's rows.jsonl).

    PYTHONPATH=$PWD python experiments/sampled/figures.py experiments/sampled

Writes ``steady_error.png`` (the steady target-observer error against T_s per graph, beside
the bound of docs/sampled.md), ``messages.png`` (messages per agent per second, periodic and
event-triggered), ``settling.png`` (settling within 0.1 m against T_s, beside the
continuous-time limit) and ``results.md``. Nothing is rerun.
"""

import json
import math
import sys
from pathlib import Path

from matplotlib.figure import Figure


def _rows(folder: Path) -> list[dict]:
    rows = [json.loads(line) for line in (folder / "rows.jsonl").read_text().splitlines()]
    gains = {}
    for r in rows:  # the steady error the derivation predicts: T_s |v_T| max_i (H^-1 D 1)_i
        key = (r["m"], r["graph"])
        if key not in gains:
            gains[key] = _gain(*key)
        r["gain_exact"] = gains[key]
        r["predicted_target"] = (None if r["period_ms"] is None else
                                 r["period_ms"] * 1e-3 * SPEED * gains[key])
    return rows


#: |v_T| of run_study.py's scenario, m/s.
SPEED = math.hypot(0.5, 0.2)


def _gain(m: int, graph: str) -> float:
    """max_i (H^-1 D 1)_i of the case's graph: D = diag(d_i), d_i = degree + a_i0 (docs/sampled.md,
    "The steady error of sampled exchange")."""
    import numpy as np
    from scipy.sparse.linalg import spsolve

    from run_study import scenario
    from ti_encircle.config import load_config
    from ti_encircle.topology import build_topology

    topo = build_topology(load_config(scenario(m, graph, "implicit", None, False, 1.0, 1)))
    d = np.diff(topo.indptr) + np.asarray(topo.a0)
    return float(np.max(np.abs(spsolve(topo.H.tocsc(), d))))


def _msgs(r):
    m = r["messages_per_agent_per_second"]
    return m["mean"] if isinstance(m, dict) else m


def _groups(rows):
    return sorted({(r["m"], r["graph"]) for r in rows}, key=lambda k: (k[0], k[1]))


def steady_figure(rows, out: Path) -> None:
    groups = _groups(rows)
    fig = Figure(figsize=(10, 3.2 * math.ceil(len(groups) / 3)), layout="constrained")
    for k, (m, g) in enumerate(groups):
        ax = fig.add_subplot(math.ceil(len(groups) / 3), 3, k + 1)
        per = sorted((r for r in rows if (r["m"], r["graph"]) == (m, g) and r["scheme"] == "sampled"
                      and not r["trigger"]), key=lambda r: r["period_ms"])
        trig = sorted((r for r in rows if (r["m"], r["graph"]) == (m, g) and r["trigger"]),
                      key=lambda r: r["period_ms"])
        ts = [r["period_ms"] for r in per]
        ax.plot(ts, [r["steady_target_error"]["q50"] for r in per], "o-", label="periodic, median member")
        ax.plot(ts, [r["steady_target_error"]["max"] for r in per], "v:", c="C0", label="periodic, worst member")
        ax.plot(ts, [r["predicted_target"] for r in per], "k-", lw=1,
                label=r"predicted $T_s |v_T| \max_i (H^{-1} D 1)_i$")
        ax.plot(ts, [r["bound_target"] for r in per], "k--", lw=0.8, alpha=0.6,
                label=r"estimate $T_s |v_T| d_{max} / \lambda_{min}(H)$")
        if trig:
            ax.plot([r["period_ms"] for r in trig], [r["steady_target_error"]["q50"] for r in trig],
                    "s", c="C3", label="event-triggered, median")
        ct = [r for r in rows if (r["m"], r["graph"]) == (m, g) and r["scheme"] == "implicit"]
        if ct:
            ax.set_title(f"M = {m}, {g}\n(continuous-time limit: {ct[0]['steady_target_error']['max']:.2g} m)",
                         fontsize=9)
        else:
            ax.set_title(f"M = {m}, {g}", fontsize=9)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("exchange period $T_s$ (ms)")
        ax.set_ylabel("steady target-observer error (m)")
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle("Sampled exchange: the steady error grows linearly with $T_s$ (last quarter of 20 s, 32 members)",
                 fontsize=10)
    fig.savefig(out / "steady_error.png", dpi=120)


def messages_figure(rows, out: Path) -> None:
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.add_subplot()
    for k, (m, g) in enumerate(_groups(rows)):
        per = sorted((r for r in rows if (r["m"], r["graph"]) == (m, g) and r["scheme"] == "sampled"
                      and not r["trigger"]), key=lambda r: r["period_ms"])
        trig = sorted((r for r in rows if (r["m"], r["graph"]) == (m, g) and r["trigger"]),
                      key=lambda r: r["period_ms"])
        ax.plot([r["period_ms"] for r in per], [_msgs(r) for r in per], "o-", c=f"C{k}", lw=0.8,
                label=f"M = {m}, {g}: periodic")
        ax.plot([r["period_ms"] for r in trig], [_msgs(r) for r in trig], "s--", c=f"C{k}",
                label=f"M = {m}, {g}: triggered")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("exchange period $T_s$ (ms)")
    ax.set_ylabel("messages per agent per second")
    ax.legend(fontsize=6, ncol=2)
    ax.set_title("Traffic: periodic (1 / T_s) and event-triggered", fontsize=10)
    fig.savefig(out / "messages.png", dpi=120)


def settling_figure(rows, out: Path) -> None:
    groups = _groups(rows)
    fig = Figure(figsize=(10, 3.2 * math.ceil(len(groups) / 3)), layout="constrained")
    for k, (m, g) in enumerate(groups):
        ax = fig.add_subplot(math.ceil(len(groups) / 3), 3, k + 1)
        for obs, c in (("target", "C0"), ("leader", "C1")):
            per = sorted((r for r in rows if (r["m"], r["graph"]) == (m, g) and r["scheme"] == "sampled"
                          and not r["trigger"]), key=lambda r: r["period_ms"])
            pts = [(r["period_ms"], r["settling_within"]["0.1"][obs]) for r in per]
            pts = [(x, q) for x, q in pts if "q50" in q]
            if pts:
                ax.errorbar([x for x, _ in pts], [q["q50"] for _, q in pts],
                            yerr=[[q["q50"] - q["q05"] for _, q in pts], [q["q95"] - q["q50"] for _, q in pts]],
                            fmt="o-", c=c, capsize=2, label=f"{obs} observer (sampled)")
            ct = [r for r in rows if (r["m"], r["graph"]) == (m, g) and r["scheme"] == "implicit"]
            if ct and "q50" in ct[0]["settling_within"]["0.1"][obs]:
                ax.axhline(ct[0]["settling_within"]["0.1"][obs]["q50"], c=c, ls=":", lw=1,
                           label=f"{obs}: continuous-time limit")
        ax.set_xscale("log")
        ax.set_xlabel("exchange period $T_s$ (ms)")
        ax.set_ylabel("settled within 0.1 m at (s)")
        ax.set_title(f"M = {m}, {g}", fontsize=9)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle("Settling within 0.1 m (median, 5-95 % over 32 members); a missing point: "
                 "the band stays above 0.1 m", fontsize=10)
    fig.savefig(out / "settling.png", dpi=120)


def table(rows) -> str:
    lines = ["| M | graph | scheme | trigger | steady error, median / worst (m) | predicted (m) | estimate (m) | "
             "within 0.1 m: target / leader, median (s) | settled < 0.01 (fraction) | msgs/agent/s | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["m"], r["graph"], r["scheme"] != "implicit",
                                         r["trigger"], r["period_ms"] or 0)):
        w = r["settling_within"]["0.1"]
        f = lambda q: f"{q['q50']:.3g}" if "q50" in q else "never"  # noqa: E731
        msgs = _msgs(r)
        lines.append(
            f"| {r['m']} | {r['graph']} | {r['scheme_label']} | {'yes' if r['trigger'] else ''} | "
            f"{r['steady_target_error']['q50']:.3g} / {r['steady_target_error']['max']:.3g} | "
            f"{'' if r['predicted_target'] is None else format(r['predicted_target'], '.3g')} | "
            f"{'' if r['bound_target'] is None else format(r['bound_target'], '.3g')} | "
            f"{f(w['target'])} / {f(w['leader'])} | {r['settling_within']['0.01']['target'].get('fraction', 0):.2f} / "
            f"{r['settling_within']['0.01']['leader'].get('fraction', 0):.2f} | "
            f"{'' if msgs is None else format(msgs, '.4g')} | {r['wall_s']:.0f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "experiments/sampled")
    rows = _rows(folder)
    steady_figure(rows, folder)
    messages_figure(rows, folder)
    settling_figure(rows, folder)
    (folder / "results.md").write_text(table(rows))
    print(f"{len(rows)} rows: wrote steady_error.png, messages.png, settling.png, results.md")


if __name__ == "__main__":
    main()
