import sys, time, statistics, os
from ti_encircle.bench.engine import bench_config, short_problem
from ti_encircle.config import load_config
from ti_encircle.topology import build_topology
from ti_encircle.problem.build import build_problem
from ti_encircle.backends.taichi.engine import Engine
m = int(sys.argv[1]); launch = sys.argv[2]; steps = int(sys.argv[3]); rep = int(sys.argv[4]) if len(sys.argv) > 4 else 5
cfg = load_config(bench_config(m, "ring", steps))
pb = build_problem(cfg, build_topology(cfg))
e = Engine(launch=launch)
e.run(short_problem(pb, 2))
ts = []; cs = []
for _ in range(rep):
    t0 = time.perf_counter(); c0 = time.process_time(); e.run(pb); ts.append(time.perf_counter() - t0); cs.append(time.process_time() - c0)
print(f"M={m} {launch} threads={os.environ.get('TI_CPU_MAX_NUM_THREADS','all')} us/step median {statistics.median(ts)/steps*1e6:.1f} min {min(ts)/steps*1e6:.1f} cpu/wall {sum(cs)/sum(ts):.2f} cpu us/step {statistics.median(cs)/steps*1e6:.1f}")
