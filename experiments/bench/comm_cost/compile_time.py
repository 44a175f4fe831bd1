"""Fresh compile of the communication instance (noise on the bench ring, M = 20), fused and per-step,
with Taichi's CFG optimisation as the tree sets it or forced: python compile_time.py on|off|tree

Run from the repository root with TI_OFFLINE_CACHE_FILE_PATH set to an empty folder.
"""
import sys, time
sys.path.insert(0, "experiments/bench/comm_cost")
from run import problem
from ti_encircle.features.communication.feature import Communication
if sys.argv[1] != "tree":
    Communication.cfg_optimization = {"fused_loop": sys.argv[1] == "on", "per_step": sys.argv[1] == "on"}
from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.bench.engine import short_problem
import os
pb = short_problem(problem(20, 10, "explicit", {"noise": {"std": 0.01}}), 2)
out = {}
for launch in ("fused_loop", "per_step"):
    eng = Engine(launch=launch)
    t0 = time.perf_counter(); c0 = time.process_time(); eng.run_raw(pb)
    out[launch] = (round(time.perf_counter() - t0, 1), round(time.process_time() - c0, 1))
print(sys.argv[1], "wall, cpu s:", out, "load", os.getloadavg()[0])
