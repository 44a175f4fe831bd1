"""The communication study's proximity-switching run (issue 13, experiments/communication/README.md,
"Switching graphs").

The scenario of ``study.py`` (100 followers, ring topology pinned at 50 followers, ensembles of 64
members, dt = 1e-3) run twice at the same dt: once with the follower graph rebuilt every 10 steps
from the followers' positions (``switching: {kind: proximity, radius: R_c, every: 10}``, pinning
kept fixed) and once on the fixed ring (the perfect graph). Written: ``switching.json`` (per
member and per recorded sample), printed: the table of the README.

    python experiments/communication/switching.py experiments/communication/switching.json
    python experiments/communication/switching.py out/switching_full.json --members 256 --t-final 8

Also ``--cost`` measures the host's rebuild cost at 100 and 1,000 followers (wall time of the
engine's switch steps, :meth:`ti_encircle.backends.taichi.switching.EngineSwitching.apply`).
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


def run(members: int, t_final: float, comm: dict | None, m: int = 100):
    """One ensemble run of the study's scenario (``m`` followers; the box grows with sqrt(m)
    so that the density stays that of 100 followers in 40 m x 40 m)."""
    from ti_encircle.simulation import simulate

    raw = scenario("ring", comm, members, t_final)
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


def analyse(sw_res, fix_res, t_final: float) -> dict:
    """Per member: the fraction of time Assumption 2.1 held, and the target observer's largest
    error over the followers (m) while it was broken, while it held, and in the last WINDOW s,
    beside the fixed ring's at the same samples; the time to reach TOL after each reconnection."""
    block = sw_res.summary["communication"]["switching"]
    t = sw_res.t
    e_sw = sw_res.target_obs_error.max(axis=2)   # (B, R)
    e_fix = fix_res.target_obs_error.max(axis=2)
    logs = [json.loads(str(v)) for v in sw_res.stats["switching_log"]]
    held = np.array([[c and not k for c, k in zip(r["samples"]["connected"],
                                                   r["samples"]["cut_off"])] for r in logs])
    late = t >= t_final - WINDOW
    per = []
    for b, r in enumerate(logs):
        h = held[b]
        row = {"fraction_of_time_held": r["steps_held"] / r["n_steps"],
               "graph_changes": r["changes"], "events": len(r["events"]),
               "broken": {"switching": float(e_sw[b, ~h].max()) if (~h).any() else None,
                          "fixed": float(e_fix[b, ~h].max()) if (~h).any() else None},
               "held": {"switching": float(e_sw[b, h].max()) if h.any() else None,
                        "fixed": float(e_fix[b, h].max()) if h.any() else None},
               "band": {"switching": float(e_sw[b, late].max()),
                        "fixed": float(e_fix[b, late].max())}}
        # reconnections: a sample where A2.1 holds after one where it did not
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
    return {"summary": {k: block[k] for k in ("kind", "radius", "every", "members",
                                               "members_assumption_2_1_held",
                                               "fraction_of_time_held")},
            "t": t.tolist(), "fraction_held": held.mean(axis=0).tolist(),
            "error_switching": _quant(e_sw), "error_fixed": _quant(e_fix),
            "per_member": per}


def cost(sizes=((100, 1), (100, 64), (1000, 1), (1000, 8)), t_final: float = 0.5) -> list:
    """Host seconds of the switch steps and the run's wall time, with and without switching."""
    import ti_encircle.backends.taichi.switching as S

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
            rows.append({"followers": m, "members": b, "t_final": t_final, "rebuilds": n,
                         "host_s": host, "host_ms_per_rebuild": 1e3 * host / max(n, 1),
                         "host_ms_per_rebuild_member": 1e3 * host / max(n, 1) / b,
                         "run_s": res.summary["wall_time"]["run_s"],
                         "run_s_fixed": fix.summary["wall_time"]["run_s"]})
            print(json.dumps(rows[-1]), flush=True)
    finally:
        S.EngineSwitching.apply = orig
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="the results file (JSON)")
    ap.add_argument("--members", type=int, default=64)
    ap.add_argument("--t-final", type=float, default=5.0)
    ap.add_argument("--cost", action="store_true", help="measure the rebuild cost instead")
    args = ap.parse_args(argv)
    path = Path(args.out)
    if args.cost:
        out = {"cost": cost()}
    else:
        comm = {"switching": {"kind": "proximity", "radius": RADIUS, "every": EVERY}}
        sw, wall_sw = run(args.members, args.t_final, comm)
        fix, wall_fix = run(args.members, args.t_final, None)
        out = analyse(sw, fix, args.t_final)
        out.update(members=args.members, t_final=args.t_final, wall_s={"switching": wall_sw,
                                                                        "fixed": wall_fix},
                   wall_time={"switching": sw.summary["wall_time"],
                              "fixed": fix.summary["wall_time"]})
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(out, indent=1))
    os.replace(tmp, path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
