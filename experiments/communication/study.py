"""The recorded study of imperfect communication (issue 13, experiments/communication/README.md).

Observers' settling time and ultimate error band against noise sigma, delay tau, loss probability
and dropout count, on a ring and a random geometric graph of 100 followers, ensembles of 64
members per point, beside the perfect graph at the same dt (explicit Euler's own chattering band).

    python experiments/communication/study.py experiments/communication/results.json        # quick
    python experiments/communication/study.py out/comm_full.json --full                      # full

Every point is one ensemble run of the Taichi engine; a point already in the output file is not
run again (delete the file to start over). ``fit.py`` reads the file and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

#: What the quick study runs (the full one in brackets, ``--full``).
QUICK = {"members": 64, "t_final": 2.0,
         "ring": {"sigma": [0.01, 0.03, 0.1, 0.3], "delay_steps": [2, 5, 20], "loss": [0.3, 0.7],
                  "dropouts": [4, 16]},
         # the random geometric graph has 3.1x the ring's links (a noisy point costs 3x): fewer
         "rgg": {"sigma": [0.1, 0.3], "delay_steps": [5], "loss": [0.7], "dropouts": [16]}}
_ALL = {"sigma": [0.003, 0.01, 0.03, 0.1, 0.3, 1.0], "delay_steps": [1, 2, 5, 10, 20, 50],
        "loss": [0.1, 0.3, 0.5, 0.7, 0.9], "dropouts": [1, 2, 4, 8, 16, 32]}
FULL = {"members": 256, "t_final": 4.0, "ring": _ALL, "rgg": _ALL}
GRAPHS = {"ring": {"kind": "ring", "pinned": {"evenly_spaced": 50}},
          "rgg": {"kind": "random_geometric", "params": {"radius": 0.15, "seed": 1},
                  "pinned": {"evenly_spaced": 50}}}
DT = 1e-3
TOLS = (1e-2, 1e-1)  # settling tolerances of the observer errors (m, m/s, m/s^2): the
                     # scenario's settle_tol, and a loose one above the noisy bands
WINDOW = 1.0     # s: the ultimate band is the largest error over the last WINDOW seconds


def scenario(graph: str, comm: dict | None, members: int, t_final: float) -> dict:
    """The study's scenario: 100 followers, uniform gains, observers 1 m off the truth."""
    raw = {
        "model": {"r": 5.6956},
        "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2]},
        "leader": {"p0": [-3.0, 2.0]},
        "followers": {"count": 100, "init": {"distribution": "uniform_box",
                                             "box": [[-20.0, 20.0], [-20.0, 20.0]], "seed": 1}},
        "topology": GRAPHS[graph],
        "observers": {"target": {"alpha": 1.0, "beta": 1.0},
                      "leader": {"gamma": 1.0, "kappa": 20.0}, "init": {"error": 1.0, "seed": 2}},
        "controller": {"l": 20.0, "theta0": 0.6283185307179586, "k1": 2.0, "k2": 3.0, "k3": 5.0,
                       "sigma": 1.0},
        "integration": {"scheme": "explicit", "dt": DT, "t_final": t_final,
                        "record_interval": 10},
        "metrics": {"settle_tol": TOLS[0]},
        "ensemble": {"size": members, "seed": 5,
                     "perturb": {"observer_error": [0.1, 1.0]}},
    }
    if comm is not None:
        raw["communication"] = comm
    return raw


def points(q: dict) -> list[tuple[str, str, float, dict | None]]:
    """(axis, graph, value, communication section) of every point."""
    out = []
    for g in GRAPHS:
        a = q[g]
        out.append(("perfect", g, 0.0, None))
        out += [("sigma", g, s, {"noise": {"std": s, "seed": 11}}) for s in a["sigma"]]
        out += [("delay", g, d * DT, {"delay": d * DT}) for d in a["delay_steps"]]
        out += [("loss", g, p, {"loss": {"model": "bernoulli", "p": p, "seed": 7}})
                for p in a["loss"]]
        # dropout: random failures with n expected by t_final (M (1 - e^(-rate T)) = n)
        out += [("dropout", g, n, {"dropout": {"rate": -math.log(1 - n / 100) / q["t_final"],
                                               "seed": 13}}) for n in a["dropouts"]]
    return out


def measure(res, t_final: float) -> dict:
    """Per member and observer: the settling time to each tolerance of :data:`TOLS` (the first
    recorded time after which its largest error over the followers stays within it; None if it
    is out at the end) and the ultimate band (the largest error over the followers in the last
    :data:`WINDOW` s). Dropped followers are left out (their recorded errors are 0)."""
    out = {}
    t = res.t
    late = t >= t_final - WINDOW
    for name, err in (("target", res.target_obs_error), ("leader", res.leader_obs_error)):
        worst = err.max(axis=2)  # (B, R) over followers
        row = {"band": worst[:, late].max(axis=1).tolist()}
        for tol in TOLS:
            settle = []
            for w in worst:
                over = np.flatnonzero(w > tol)
                settle.append(0.0 if not len(over) else
                              None if over[-1] == len(w) - 1 else float(t[over[-1] + 1]))
            row[f"settling_{tol:g}"] = settle
        out[name] = row
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="the results file (JSON); points already in it are kept")
    ap.add_argument("--full", action="store_true", help="the full study (much longer)")
    args = ap.parse_args(argv)
    from ti_encircle.simulation import simulate

    q = FULL if args.full else QUICK
    path = Path(args.out)
    done = json.loads(path.read_text()) if path.exists() else {"settings": q, "window": WINDOW,
                                                               "points": []}
    have = {(p["axis"], p["graph"], p["value"]) for p in done["points"]}
    for axis, graph, value, comm in points(q):
        if (axis, graph, value) in have:
            continue
        t0 = time.perf_counter()
        res = simulate(scenario(graph, comm, q["members"], q["t_final"]))
        row = {"axis": axis, "graph": graph, "value": value, "wall_s": time.perf_counter() - t0,
               **measure(res, q["t_final"])}
        c = res.summary.get("communication", {})
        if "dropout" in c:
            d = c["dropout"]
            row["dropped"] = [m["dropped"] for m in d["per_member"]]
            row["assumption_2_1_broken"] = d["members_assumption_2_1_broken"]
            row["members_cut_off"] = sum(any(e["cut_off"] for e in m["events"])
                                         for m in d["per_member"])  # some follower unpinned
            row["cut_off"] = [max((len(e["cut_off"]) for e in m["events"]), default=0)
                              for m in d["per_member"]]
        if "delivered_fraction" in c:
            row["delivered_fraction"] = c["delivered_fraction"]
        done["points"].append(row)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(done, indent=1))
        os.replace(tmp, path)  # atomic: an interrupted study resumes
        b = np.array(row["target"]["band"])
        print(f"{axis:8s} {graph:5s} {value:<8g} band median {np.median(b):.3g} "
              f"({row['wall_s']:.1f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
