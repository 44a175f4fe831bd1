# A/B at the paper size: this process runs one code tree (PYTHONPATH), 3 runs of 100k steps, prints the median
import sys, time, statistics
from ti_encircle.bench.engine import bench_config, short_problem
from ti_encircle.config import load_config
from ti_encircle.topology import build_topology
from ti_encircle.problem.build import build_problem
from ti_encircle.backends.taichi.engine import Engine
cfg = load_config(bench_config(4, "ring", 100000)); pb = build_problem(cfg, build_topology(cfg))
e = Engine(); e.run(short_problem(pb, 2)); ts = []
for _ in range(int(sys.argv[1])):
    t0 = time.perf_counter(); e.run(pb); ts.append(time.perf_counter() - t0)
print(sys.argv[2], "us/step", round(statistics.median(ts) / 1e5 * 1e6, 3), [round(t/1e5*1e6, 3) for t in ts])
