"""The communication study's proximity-switching run (issue 13, experiments/communication/README.md,
"Switching graphs").

The scenario of ``study.py`` (100 followers, ring topology pinned at 50 followers, ensembles of 64
members, dt = 1e-3) run twice at the same dt: once with the follower graph rebuilt every 10 steps
from the followers' positions (``switching: {kind: proximity, radius: R_c, every: 10}``, pinning
kept fixed) and once on the fixed ring (the perfect graph). Written: ``switching.json`` (per
member; ``switching.npz``: per member and recorded sample), printed: the table of the README.

    python experiments/communication/switching.py experiments/communication/switching.json
    python experiments/communication/switching.py experiments/communication/switching.json --report
    python experiments/communication/switching.py experiments/communication/switching_cost.json --cost
    python experiments/communication/switching.py out/switching_full.json --members 256 --t-final 8

Also ``--cost`` measures the host's rebuild cost at 100 and 1,000 followers (wall time of the
engine's switch steps, :meth:`ti_encircle.features.switching.taichi.EngineSwitching.apply`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from study import scenario  # noqa: E402

RADIUS = 4.0   # m: R_c; the final ring's neighbours are 2 pi 20 / 101 = 1.24 m apart
EVERY = 10     # steps between rebuilds (10 ms)
TOL = 1e-2     # the scenario's settle_tol
WINDOW = 1.0   # s: the ultimate band window, as in study.py


def run(members: int, t_final: float, comm: dict | None, m: int = 100, offset: float = 0.0):
    """One ensemble run of the study's scenario (``m`` followers; the box grows with sqrt(m)
    so that the density stays that of 100 followers in 40 m x 40 m); ``offset`` > 0 also moves
    each member's followers within a disk of that radius (m) around their positions."""
    from ti_encircle.simulation import simulate

    raw = scenario("ring", comm, members, t_final)
    if offset > 0:
        raw["ensemble"]["perturb"]["follower_offset"] = offset
    if m != 100:
        half = 20.0 * (m / 100) ** 0.5
        raw["followers"]["count"] = m
        raw["followers"]["init"]["box"] = [[-half, half], [-half, half]]
        raw["topology"]["pinned"] = {"evenly_spaced": m // 2}
        raw["controller"]["l"] = 20.0 * (m / 100) ** 0.5
    if members == 1:
        raw.pop("ensemble")
    t0 = time.perf_counter()
    res = simulate(raw)
    return res, time.perf_counter() - t0


def _quant(a, axis=0) -> dict:
    a = np.asarray(a, np.float64)
    return {q: np.quantile(a, v, axis=axis).tolist() for q, v in
            (("q10", 0.1), ("median", 0.5), ("q90", 0.9))}


SETTLED = 0.5  # s: after the fixed ring's observers have settled (0.33 s in study.py)


def samples(sw_res, fix_res) -> dict:
    """Per member and recorded sample: the target observer's largest error over the followers
    (m) with switching and on the fixed ring, and the switching graph's state."""
    logs = [json.loads(str(v)) for v in sw_res.stats["switching_log"]]
    lam = [[np.nan if v is None else v for v in r["samples"]["lambda_min_h"]] for r in logs]
    return {"t": sw_res.t, "e_switching": sw_res.target_obs_error.max(axis=2),
            "e_fixed": fix_res.target_obs_error.max(axis=2),
            "connected": np.array([r["samples"]["connected"] for r in logs], bool),
            "cut_off": np.array([r["samples"]["cut_off"] for r in logs], np.int64),
            "lambda_min_h": np.array(lam, np.float64),
            "steps_held": np.array([r["steps_held"] for r in logs]),
            "n_steps": np.array([r["n_steps"] for r in logs]),
            "changes": np.array([r["changes"] for r in logs]),
            "events": np.array([len(r["events"]) for r in logs])}


def _settling(e, t) -> float | None:
    over = np.flatnonzero(e > TOL)
    return 0.0 if not len(over) else None if over[-1] == len(e) - 1 else float(t[over[-1] + 1])


def analyse(d: dict, t_final: float) -> dict:
    """Per member: the fraction of time Assumption 2.1 held; the largest error while it was
    broken and while it held after SETTLED s, and in the last WINDOW s, beside the fixed ring's at
    the same samples; the settling time to TOL of both, the first time no follower was cut off,
    and the time back within TOL after each reconnection."""
    t = np.asarray(d["t"])
    e_sw, e_fix = np.asarray(d["e_switching"]), np.asarray(d["e_fixed"])
    held = np.asarray(d["connected"], bool) & (np.asarray(d["cut_off"]) == 0)
    none_cut = np.asarray(d["cut_off"]) == 0
    late = t >= t_final - WINDOW
    after = t >= SETTLED
    per = []

    def mx(e, sel):
        return float(e[sel].max()) if sel.any() else None

    for b in range(e_sw.shape[0]):
        h = held[b]
        first = np.flatnonzero(none_cut[b])
        row = {"fraction_of_time_held": float(d["steps_held"][b] / d["n_steps"][b]),
               "graph_changes": int(d["changes"][b]), "events": int(d["events"][b]),
               "broken": {"switching": mx(e_sw[b], ~h & after),
                          "fixed": mx(e_fix[b], ~h & after)},
               "held": {"switching": mx(e_sw[b], h & after), "fixed": mx(e_fix[b], h & after)},
               "band": {"switching": mx(e_sw[b], late), "fixed": mx(e_fix[b], late)},
               "settling": {"switching": _settling(e_sw[b], t), "fixed": _settling(e_fix[b], t)},
               "first_nobody_cut_off": float(t[first[0]]) if len(first) else None,
               "lambda_min_h_end": float(d["lambda_min_h"][b, -1])}
        rec = []
        for i in np.flatnonzero(h[1:] & ~h[:-1]) + 1:
            nxt = np.flatnonzero(~h[i:])
            stop = i + (nxt[0] if len(nxt) else len(h) - i)
            ok = np.flatnonzero(e_sw[b, i:stop] <= TOL)
            rec.append({"t": float(t[i]), "held_for": float(t[stop - 1] - t[i]),
                        "error_at": float(e_sw[b, i]),
                        "to_tol": float(t[i + ok[0]] - t[i]) if len(ok) else None})
        row["reconnections"] = rec
        per.append(row)
    f = np.array([p["fraction_of_time_held"] for p in per])
    return {"summary": {"members": len(per),
                        "members_assumption_2_1_held": int(sum(held.all(axis=1))),
                        "fraction_of_time_held": {"mean": float(f.mean()), "min": float(f.min()),
                                                  "max": float(f.max())}},
            "t": t.tolist(), "fraction_held": held.mean(axis=0).tolist(),
            "error_switching": _quant(e_sw), "error_fixed": _quant(e_fix),
            "per_member": per}


def cost(sizes=((100, 1), (100, 64), (1000, 1), (1000, 8)), t_final: float = 0.5) -> list:
    """Host seconds of the switch steps and the run's wall time: with proximity switching, on
    the fixed ring (the plain kernels), and on the fixed ring through the communication path
    (a schedule of one graph: the kernels the switching run uses, without its rebuilds)."""
    import ti_encircle.features.switching.taichi as S

    spent = {"s": 0.0, "n": 0}
    orig = S.EngineSwitching.apply

    def timed(self, k, buf, which):
        t0 = time.perf_counter()
        out = orig(self, k, buf, which)
        if self.spec.is_switch(k):
            spent["s"] += time.perf_counter() - t0
            spent["n"] += 1
        return out

    S.EngineSwitching.apply = timed
    rows = []
    try:
        for m, b in sizes:
            spent.update(s=0.0, n=0)
            res, wall = run(b, t_final, {"switching": {"kind": "proximity",
                                                       "radius": RADIUS, "every": EVERY}}, m)
            host, n = spent["s"], spent["n"]
            fix, wall_fix = run(b, t_final, None, m)
            one = {"switching": {"kind": "schedule", "graphs": [{"kind": "ring"}],
                                 "dwell": t_final}}  # the same kernels, one graph, 1 rebuild
            spent.update(s=0.0, n=0)
            comm_fix, _ = run(b, t_final, one, m)
            rows.append({"followers": m, "members": b, "t_final": t_final, "rebuilds": n,
                         "host_s": host, "host_ms_per_rebuild": 1e3 * host / max(n, 1),
                         "host_ms_per_rebuild_member": 1e3 * host / max(n, 1) / b,
                         "run_s": res.summary["wall_time"]["run_s"],
                         "run_s_fixed": fix.summary["wall_time"]["run_s"],
                         "run_s_fixed_comm_path": comm_fix.summary["wall_time"]["run_s"]})
            print(json.dumps(rows[-1]), flush=True)
    finally:
        S.EngineSwitching.apply = orig
    return rows


def _med(values) -> str:
    v = np.array([x for x in values if x is not None], np.float64)
    if not v.size:
        return "–"
    return f"{np.median(v):.3g} ({np.quantile(v, 0.1):.3g}-{np.quantile(v, 0.9):.3g})"


def report(out: dict) -> str:
    """The README's table from a results file (medians over the members, 10-90 % in brackets)."""
    per = out["per_member"]
    s = out["summary"]
    f = s["fraction_of_time_held"]
    rec = [r for p in per for r in p["reconnections"]]
    lines = [
        f"proximity R_c = {RADIUS:g} m every {EVERY} steps, {s['members']} members, "
        f"t_final = {out['t_final']:g} s, follower offset {out.get('offset', 0):g} m",
        f"Assumption 2.1 held throughout in {s['members_assumption_2_1_held']} of "
        f"{s['members']} members; fraction of time held: mean {f['mean']:.3f} "
        f"(min {f['min']:.3f}, max {f['max']:.3f})",
        f"graph changes per member: {_med([p['graph_changes'] for p in per])}; "
        f"events: {_med([p['events'] for p in per])}",
        "",
        "| largest target-observer error over the followers (m) | switching | fixed ring |",
        "|---|---|---|",
    ]
    for key, what in (("broken", f"while Assumption 2.1 is broken, t >= {SETTLED:g} s"),
                      ("held", f"while it holds, t >= {SETTLED:g} s"),
                      ("band", f"last {WINDOW:g} s (the band)")):
        lines.append(f"| {what} | {_med([p[key]['switching'] for p in per])} | "
                     f"{_med([p[key]['fixed'] for p in per])} |")
    st = [p["settling"]["switching"] for p in per]
    lines += [f"| settling time to {TOL:g}, s (members that settle) | {_med(st)} "
              f"({sum(v is not None for v in st)}) | {_med([p['settling']['fixed'] for p in per])} |",
              f"| first time no follower is cut off, s | "
              f"{_med([p['first_nobody_cut_off'] for p in per])} | 0 |",
              f"| lambda_min(H) at the end | {_med([p['lambda_min_h_end'] for p in per])} | "
              "(fixed ring) |"]
    reached = [r["to_tol"] for r in rec if r["to_tol"] is not None]
    lines += ["", f"reconnections: {len(rec)} over the members; error at the reconnection "
              f"{_med([r['error_at'] for r in rec])} m; back within {TOL:g} in "
              f"{len(reached)} of them, after {_med(reached)} s; held for "
              f"{_med([r['held_for'] for r in rec])} s"]
    t = np.array(out["t"])
    fh = np.array(out["fraction_held"])
    marks = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, out["t_final"]]
    lines += ["", "| t (s) | " + " | ".join(f"{x:g}" for x in marks) + " |",
              "|---|" + "---:|" * len(marks)]
    idx = [int(np.argmin(np.abs(t - x))) for x in marks]
    lines.append("| members held | " + " | ".join(f"{fh[i]:.2f}" for i in idx) + " |")
    for name, key in (("error, switching (median)", "error_switching"),
                      ("error, fixed ring (median)", "error_fixed")):
        lines.append(f"| {name} | " + " | ".join(f"{out[key]['median'][i]:.3g}" for i in idx)
                     + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="the results file (JSON)")
    ap.add_argument("--members", type=int, default=64)
    ap.add_argument("--t-final", type=float, default=5.0)
    ap.add_argument("--cost", action="store_true", help="measure the rebuild cost instead")
    ap.add_argument("--report", action="store_true", help="print the table of an existing file")
    ap.add_argument("--offset", type=float, default=0.0,
                    help="ensemble.perturb.follower_offset (m) of both runs (default 0)")
    args = ap.parse_args(argv)
    path = Path(args.out)
    if args.report:  # from the per-sample arrays: the analysis can change without a rerun
        out = json.loads(path.read_text())
        d = dict(np.load(path.with_suffix(".npz")))
        out.update({k: v for k, v in analyse(d, out["t_final"]).items()})
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(out, indent=1))
        os.replace(tmp, path)
        print(report(out))
        return 0
    if args.cost:
        out = {"cost": cost()}
    else:
        comm = {"switching": {"kind": "proximity", "radius": RADIUS, "every": EVERY}}
        sw, wall_sw = run(args.members, args.t_final, comm, offset=args.offset)
        fix, wall_fix = run(args.members, args.t_final, None, offset=args.offset)
        d = samples(sw, fix)
        np.savez_compressed(path.with_suffix(".npz"), **d)  # per member and sample
        out = analyse(d, args.t_final)
        out.update(members=args.members, t_final=args.t_final, offset=args.offset,
                   radius=RADIUS, every=EVERY,
                   wall_s={"switching": wall_sw, "fixed": wall_fix},
                   wall_time={"switching": sw.summary["wall_time"],
                              "fixed": fix.summary["wall_time"]})
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(out, indent=1))
    os.replace(tmp, path)
    if not args.cost:
        print(report(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
