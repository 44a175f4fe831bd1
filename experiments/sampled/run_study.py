"""The recorded study of issue 27 item 4: the steady error and settling of sampled exchange
against the exchange period T_s, periodic and event-triggered, beside the continuous-time limit.

    PYTHONPATH=$PWD python experiments/sampled/run_study.py --out experiments/sampled
    PYTHONPATH=$PWD python experiments/sampled/figures.py experiments/sampled

Each case is an ensemble of 32 members (``ensemble.perturb.observer_error: [0.5, 5]`` m: each
member's observers start at its own offset from the truth) of ``ti_encircle.config.scenarios.
random_swarm(M, graph)`` (uniform gains of 1, followers in a box that grows with sqrt(M)) with
every tenth follower pinned, dt = 1 ms, t_final = 20 s. Schemes: ``sampled`` at T_s = 1, 4, 16
and 64 ms (periodic; the event-triggered rule {constant: 0.01, decaying: 0.5, rate: 1} at 4 and
16 ms), and the continuous-time limit (``implicit``) at M = 100 and 1,000. Per case: the settling times of
both observers (median and 5-95 % over the members, the settled fraction), the steady error
(the largest target-observer error over the followers and the last quarter of the horizon, per
member: median and max over members) beside the bound T_s |v_T| d_max / lambda_min(H) of
docs/sampled.md, and messages per agent per second. Rows are appended to ``rows.jsonl`` as each
case finishes (a rerun skips the cases already there).
"""

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from ti_encircle import simulate
from ti_encircle.config.scenarios import random_swarm

GRAPHS = ("ring", "grid", "watts_strogatz", "random_geometric")
PERIODS_MS = (1, 4, 16, 64)
TRIGGERED_MS = (4, 16)
TRIGGER = {"kind": "threshold", "constant": 0.01, "decaying": 0.5, "rate": 1.0}
MEMBERS = 32


def scenario(m: int, graph: str, scheme: str, period_ms: int | None, trigger: bool,
             t_final: float, members: int) -> dict:
    raw = random_swarm(m, graph)
    raw["topology"]["pinned"] = {"evenly_spaced": max(1, m // 10)}
    raw["integration"] = {"dt": 1e-3, "t_final": t_final, "record_interval": 50,
                          "scheme": scheme}
    if scheme == "sampled":
        raw["communication"] = {"period": period_ms * 1e-3, **({"trigger": TRIGGER} if trigger else {})}
    raw["ensemble"] = {"size": members, "seed": 1, "perturb": {"observer_error": [0.5, 5.0]}}
    raw["output"] = {"dir": "out/sampled_study"}
    return raw


def cases(quick: bool):
    sizes = ((100, GRAPHS), (1000, ("ring",))) if not quick else ((30, ("ring", "grid")),)
    for m, graphs in sizes:
        for g in graphs:
            yield dict(m=m, graph=g, scheme="implicit", period_ms=None, trigger=False)
            for p in PERIODS_MS if m <= 100 else (1, 16, 64):
                yield dict(m=m, graph=g, scheme="sampled", period_ms=p, trigger=False)
            for p in TRIGGERED_MS if m <= 100 else (16,):
                yield dict(m=m, graph=g, scheme="sampled", period_ms=p, trigger=True)


#: Tolerances of the settling times computed here from the recorded errors (m): the run's own
#: settle_tol and one above the band of sampled exchange at the longer periods.
TOLERANCES = (0.01, 0.1, 1.0)


def _settle(t, err, tol):
    """Per member, the first recorded time after which the largest observer error over the
    followers stays below ``tol`` (None: not by t_final)."""
    e = np.asarray(err).max(axis=2)  # (B, R)
    out = []
    for row in e:
        bad = np.nonzero(~(row < tol))[0]
        out.append(None if bad.size and bad[-1] == row.size - 1 else
                   float(t[bad[-1] + 1]) if bad.size else float(t[0]))
    return out


def _q(v):
    n = len(v)
    v = [x for x in v if x is not None]
    if not v:
        return {"fraction": 0.0}
    return {"fraction": len(v) / n, "q05": float(np.quantile(v, 0.05)),
            "q50": float(np.median(v)), "q95": float(np.quantile(v, 0.95))}


def run_case(c: dict, t_final: float, members: int) -> dict:
    raw = scenario(c["m"], c["graph"], c["scheme"], c["period_ms"], c["trigger"], t_final, members)
    t0 = time.perf_counter()
    res = simulate(raw, progress=False)
    wall = time.perf_counter() - t0
    s = res.summary
    t = np.asarray(res.t)
    tail = t >= 0.75 * t[-1]
    err_t = np.asarray(res.target_obs_error)[:, tail].max(axis=(1, 2))  # per member, m
    err_l = np.asarray(res.leader_obs_error)[:, tail].max(axis=(1, 2))
    topo = res.topology
    d_max = float(np.max(np.diff(topo.indptr) + np.asarray(topo.a0)))
    speed = float(np.hypot(*raw["target"]["v0"]))
    within = {f"{tol:g}": {"target": _q(_settle(t, res.target_obs_error, tol)),
                           "leader": _q(_settle(t, res.leader_obs_error, tol))}
              for tol in TOLERANCES}
    row = {**c, "members": members, "settling_within": within, "t_final": t_final, "lambda_min_H": float(topo.lambda_min_h),
           "d_max": d_max, "scheme_label": res.scheme_label,
           "settling_target": _q(res.member_settling("target_observer")),
           "settling_leader": _q(res.member_settling("leader_observer")),
           "steady_target_error": {"q50": float(np.median(err_t)), "max": float(err_t.max())},
           "steady_leader_error": {"q50": float(np.median(err_l)), "max": float(err_l.max())},
           "bound_target": (None if c["period_ms"] is None else
                            c["period_ms"] * 1e-3 * speed * d_max / float(topo.lambda_min_h)),
           "messages_per_agent_per_second": (s.get("exchange") or {}).get(
               "messages_per_agent_per_second"),
           "wall_s": wall, "load": os.getloadavg()[0]}
    return row


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="experiments/sampled")
    ap.add_argument("--quick", action="store_true", help="a small check of the driver")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / ("rows_quick.jsonl" if a.quick else "rows.jsonl")
    done = set()
    if path.exists():
        done = {json.dumps({k: r[k] for k in ("m", "graph", "scheme", "period_ms", "trigger")})
                for r in map(json.loads, path.read_text().splitlines())}
    t_final, members = (2.0, 4) if a.quick else (20.0, MEMBERS)
    for c in cases(a.quick):
        key = json.dumps(c)
        if key in done:
            continue
        row = run_case(c, t_final, members)
        with path.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(f"{c['m']:>5} {c['graph']:<17} {row['scheme_label']:<45} trigger={c['trigger']!s:<5} "
              f"steady {row['steady_target_error']['q50']:.3g} (bound {row['bound_target'] or math.nan:.3g}) "
              f"within 0.1: T {row['settling_within']['0.1']['target'].get('q50', math.nan):.3g} "
              f"L {row['settling_within']['0.1']['leader'].get('q50', math.nan):.3g} "
              f"msgs {row['messages_per_agent_per_second']} wall {row['wall_s']:.0f} s load {row['load']:.1f}",
              flush=True)


if __name__ == "__main__":
    main()
