"""What Taichi's CFG optimisation is worth to the perfect-link step: python plain_cfg.py on|off M

The bench's ring case (``run.py``'s), fused launch, one member; ``off`` compiles the plain
instance without the optimisation. One process per setting: run on and off in turn, twice, on a
quiet machine, each with its own TI_OFFLINE_CACHE_FILE_PATH.
"""
import statistics
import sys
import time

sys.path.insert(0, "experiments/bench/comm_cost")
from run import problem  # noqa: E402

from ti_encircle.backends.taichi import schemes  # noqa: E402

if sys.argv[1] == "off":
    schemes.registry.cfg_optimization = lambda *a, **k: False
from ti_encircle.backends.taichi.engine import Engine  # noqa: E402
from ti_encircle.bench.engine import short_problem  # noqa: E402

m = int(sys.argv[2])
steps = max(20, int(2e6 / (m + 1)))
pb = problem(m, steps, "explicit", None)
eng = Engine(launch="fused_loop")
eng.run_raw(short_problem(pb, 2))
ts = []
for _ in range(5):
    t0 = time.perf_counter()
    eng.run_raw(pb)
    ts.append((time.perf_counter() - t0) / steps * 1e6)
print(sys.argv[1], m, "us/step", round(statistics.median(ts), 2))
