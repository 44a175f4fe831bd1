"""The eight-case sweep in this process and on a LocalCluster of 2 workers, with CPU times.

Run from the repository root: ``python experiments/distributed/cpu_eight.py [out/dir]``. Prints
one JSON line per executor: the wall time, the CPU time of this process and of each worker
process (user + system, s), and the machine's load (``os.getloadavg``) before and after. On a
machine shared with other users the wall time depends on the CPU share this login session gets
(see README.md here); the CPU times do not.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path


def cpu(t=None) -> float:
    t = t or os.times()
    return t.user + t.system


def main() -> None:
    from ti_encircle.studies import sweep
    from ti_encircle.studies.executors import DaskExecutor, InProcessExecutor

    root = Path(sys.argv[1] if len(sys.argv) > 1 else "out/distributed/cpu_eight")
    exp_path = Path(__file__).with_name("eight.yaml")
    exp = sweep.load_experiment(exp_path)
    cases = sweep.build_cases(exp, exp_path)
    for name in ("inprocess", "workers2"):
        load0 = os.getloadavg()
        c0, t0 = cpu(), time.perf_counter()
        ex = InProcessExecutor() if name == "inprocess" else DaskExecutor(workers=2)
        workers = {}
        with ex:
            sweep.run_sweep(exp, exp_path, cases, root / name, force=True, quiet=True,
                            figures=False, executor=ex)
            if name == "workers2":
                workers = {a: cpu(os.times_result(t)) for a, t in
                           ex.client.run(lambda: tuple(os.times())).items()}
            wall = time.perf_counter() - t0
        print(json.dumps({"executor": name, "wall_s": round(wall, 1),
                          "driver_cpu_s": round(cpu() - c0, 1),
                          "worker_cpu_s": [round(v, 1) for v in workers.values()],
                          "load_before": [round(x, 2) for x in load0],
                          "load_after": [round(x, 2) for x in os.getloadavg()]}), flush=True)


if __name__ == "__main__":
    main()
