"""Side-by-side cost of a step: imperfect links against perfect ones, sampled against explicit.

Issue 27 items 1 and 5. Every variant of one case is built in one process and timed interleaved
(round r times each variant once, in turn), so that a change of the machine's load hits every
variant alike; the median over rounds is reported, with the load average before and after, and
the median over rounds of each round's ratio to the base (``ratio_of_rounds``), and the ratio of
the median CPU times of the process (``cpu_ratio``; one member runs on one thread).

    python experiments/bench/comm_cost/run.py comm 100          # perfect, noise, loss, delay
    python experiments/bench/comm_cost/run.py sampled 10000     # explicit and sampled, T_s = dt

The scenario is the bench's ring case (:func:`ti_encircle.bench.engine.bench_config`) at
dt = 1e-3, one member, the fused launch (``--launch`` to change it). Prints one JSON line.
"""

import argparse
import json
import os
import statistics
import sys
import time

from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.bench.engine import bench_config, short_problem
from ti_encircle.config import load_config
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology

COMM = {"perfect": None, "noise": {"noise": {"std": 0.01}},
        "loss": {"loss": {"model": "bernoulli", "p": 0.2}}, "delay": {"delay": 0.002}}


def problem(m: int, steps: int, scheme: str, comm):
    raw = bench_config(m, "ring", steps)
    raw["integration"].update(dt=1e-3, t_final=steps * 1e-3, scheme=scheme)
    if comm is not None:
        raw["communication"] = comm
    cfg = load_config(raw)
    return build_problem(cfg, build_topology(cfg), scheme=scheme)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=["comm", "sampled"])
    ap.add_argument("m", type=int)
    ap.add_argument("--steps", type=int, default=0, help="steps a run (default: ~4e6 / M, >= 20)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--launch", default="fused_loop")
    ap.add_argument("--tag", default="")
    a = ap.parse_args()
    steps = a.steps or max(20, int(4e6 / (a.m + 1)))
    if a.what == "comm":
        pbs = {k: problem(a.m, steps, "explicit", c) for k, c in COMM.items()}
    else:
        pbs = {"explicit": problem(a.m, steps, "explicit", None),
               "sampled": problem(a.m, steps, "sampled", {})}
    eng = Engine(launch=a.launch)
    for pb in pbs.values():  # compile (or load from the offline cache), warm up
        eng.run_raw(short_problem(pb, 2))
    load0 = os.getloadavg()
    us = {k: [] for k in pbs}
    cpu = {k: [] for k in pbs}  # the process's CPU time: less sensitive to a shared machine
    for _ in range(a.rounds):
        for k, pb in pbs.items():
            t0, c0 = time.perf_counter(), time.process_time()
            eng.run_raw(pb)
            us[k].append((time.perf_counter() - t0) / pb.n_steps * 1e6)
            cpu[k].append((time.process_time() - c0) / pb.n_steps * 1e6)
    load1 = os.getloadavg()
    base = "perfect" if a.what == "comm" else "explicit"
    med = {k: statistics.median(v) for k, v in us.items()}
    cmed = {k: statistics.median(v) for k, v in cpu.items()}
    row = {"what": a.what, "M": a.m, "steps": steps, "rounds": a.rounds, "launch": a.launch,
           "tag": a.tag, "load_1min": [load0[0], load1[0]],
           "us_per_step": {k: round(v, 2) for k, v in med.items()},
           "ratio": {k: round(v / med[base], 2) for k, v in med.items()},
           # per round, each variant against the base timed just before it: robust to load
           "ratio_of_rounds": {k: round(statistics.median(x / y for x, y in zip(v, us[base])), 2)
                               for k, v in us.items()},
           "cpu_us_per_step": {k: round(v, 2) for k, v in cmed.items()},
           "cpu_ratio": {k: round(v / cmed[base], 2) for k, v in cmed.items()}}
    print(json.dumps(row))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
