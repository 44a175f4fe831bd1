"""integration.precision: the engine's speed at f32 against f64, side by side in one process.

Run from the repository root: ``python experiments/precision/speed.py M STEPS LAUNCH`` (e.g.
``1000 2000 fused_loop``, ``100000 50 per_step``): the bench's ring scenario
(``ti_encircle.bench.engine.bench_config``), both engines compiled first, then three runs each,
alternating; prints the median µs per step and the process's CPU time over wall time.
"""

import os
import statistics
import sys
import time

from ti_encircle.bench.engine import bench_config, short_problem
from ti_encircle.config import load_config
from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology


def main():
    m, steps, launch = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    cfg = load_config(bench_config(m, "ring", steps))
    pb = build_problem(cfg, build_topology(cfg))
    engines = {p: Engine(precision=p, launch=launch) for p in ("f64", "f32")}
    for e in engines.values():
        e.run(short_problem(pb, 2))
    logs = {p: [] for p in engines}
    for _ in range(3):
        for p, e in engines.items():
            c0, t0 = time.process_time(), time.perf_counter()
            e.run(pb)
            logs[p].append((time.perf_counter() - t0, time.process_time() - c0))
    out = {p: (statistics.median(w for w, _ in v) / steps * 1e6, sum(c for _, c in v) / sum(w for w, _ in v))
           for p, v in logs.items()}
    print(f"M={m} {launch} load {os.getloadavg()[0]:.2f}: "
          + ", ".join(f"{p} {us:.1f} us/step (cpu/wall {cw:.2f})" for p, (us, cw) in out.items())
          + f"; f32/f64 time {out['f32'][0] / out['f64'][0]:.3f}")


if __name__ == "__main__":
    main()
