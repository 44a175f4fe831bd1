"""The fused loop against per-step launches for one swarm, by size: the measurement behind
``integration.launch: auto`` (ti_encircle/problem/launch_choice.py, PER_STEP_MIN_AGENTS).

    PYTHONPATH=$PWD python experiments/bench/launch/measure.py --sizes 1000,3000,10000,30000,100000 \
        --repeat 3 --out experiments/bench/launch/launch.json

The bench's ring case (``ti-encircle bench``: M followers on a ring, sqrt(M) pinned, explicit,
dt = 1e-4), both launches compiled first in one process, then timed alternately (fused,
per-step, per-step, fused, ...) so that both see the same load; the median ms a step of each and
their ratio, the 1-minute load average before and after each size. Run it on a quiet machine: a
loaded one hides the second core the per-step launch uses.
"""

import argparse
import json
import os
import statistics
import time

from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.bench.engine import bench_config, short_problem
from ti_encircle.config import load_config
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1000,3000,10000,30000,100000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--agent-steps", type=float, default=2e7)
    ap.add_argument("--out")
    a = ap.parse_args()
    rows = []
    for m in (int(s) for s in a.sizes.split(",")):
        steps = max(20, int(a.agent_steps / (m + 1)))
        cfg = load_config(bench_config(m, "ring", steps))
        pb = build_problem(cfg, build_topology(cfg), scheme="explicit")
        engines = {ln: Engine(launch=ln) for ln in ("fused_loop", "per_step")}
        for e in engines.values():
            e.run_raw(short_problem(pb, 2))  # compiled (or loaded) before timing
        load0 = os.getloadavg()[0]
        times = {ln: [] for ln in engines}
        order = [ln for r in range(a.repeat) for ln in (("fused_loop", "per_step") if r % 2 == 0
                                                       else ("per_step", "fused_loop"))]
        for ln in order:
            t0 = time.perf_counter()
            engines[ln].run_raw(pb)
            times[ln].append((time.perf_counter() - t0) / pb.n_steps * 1e3)
        med = {ln: statistics.median(v) for ln, v in times.items()}
        row = {"followers": m, "steps": pb.n_steps, "ms_per_step": med, "runs": times,
               "fused_over_per_step": med["fused_loop"] / med["per_step"],
               "load_before": load0, "load_after": os.getloadavg()[0]}
        rows.append(row)
        print(f"M = {m:>8,}: fused {med['fused_loop']:.3f} ms/step, per-step {med['per_step']:.3f}, "
              f"fused/per-step {row['fused_over_per_step']:.2f} (load {load0:.2f} -> "
              f"{row['load_after']:.2f})", flush=True)
    if a.out:
        with open(a.out, "w") as fh:
            json.dump({"rows": rows, "cpu_count": os.cpu_count()}, fh, indent=1)


if __name__ == "__main__":
    main()
