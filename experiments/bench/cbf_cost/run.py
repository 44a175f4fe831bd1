"""Side by side: a step with the barrier-function safety filter against the plain step (issue 26).

    python experiments/bench/cbf_cost/run.py 100000 --steps 10 --rounds 3

The bench's ring case (:func:`ti_encircle.bench.engine.bench_config`: followers uniform in a box
that grows with sqrt(M), explicit, dt = 1e-4), three variants built in one process and timed
interleaved (round r times each once, in turn): plain; proximity measured (``vehicle.radius``
0.1, no avoidance); and ``safety: {method: cbf, radius: 0.25, max_accel: 5}`` (the collisions
study's filter: sensing radius 4 d_s, at most 8 neighbours). ``launch: auto``. Prints one JSON
line: the median time a step and the median of each round's ratio to the plain step.
"""

import argparse
import json
import os
import statistics
import time

from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.bench.engine import bench_config
from ti_encircle.config import load_config
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology

VARIANTS = {
    "plain": {},
    "proximity": {"vehicle": {"radius": 0.1}},
    "cbf": {"vehicle": {"radius": 0.1},
            "safety": {"method": "cbf", "radius": 0.25, "max_accel": 5.0}},
}


def problem(m: int, steps: int, extra: dict):
    raw = {**bench_config(m, "ring", steps), **extra}
    cfg = load_config(raw)
    return build_problem(cfg, build_topology(cfg))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("m", type=int)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    pbs = {k: problem(a.m, a.steps, v) for k, v in VARIANTS.items()}
    eng = Engine(launch="auto")
    for pb in pbs.values():  # compile and warm up
        eng.run(pb)
    load0 = os.getloadavg()[0]
    times = {k: [] for k in pbs}
    for _ in range(a.rounds):
        for k, pb in pbs.items():
            t0 = time.perf_counter()
            eng.run(pb)
            times[k].append((time.perf_counter() - t0) / a.steps)
    ratios = {k: statistics.median(t / p for t, p in zip(times[k], times["plain"])) for k in pbs}
    print(json.dumps({"M": a.m, "steps": a.steps, "rounds": a.rounds,
                      "load_1min": [load0, os.getloadavg()[0]],
                      "ms_per_step": {k: round(statistics.median(v) * 1e3, 3) for k, v in times.items()},
                      "ratio_of_rounds": {k: round(r, 2) for k, r in ratios.items()}}))


if __name__ == "__main__":
    main()
