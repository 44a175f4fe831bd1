"""Issue 18, item 6: the implicit scheme's cost per observer sweep against the explicit step.

Run from the repository root::

    python experiments/bench/implicit/per_sweep.py --sizes 1000,100000 --out experiments/bench/implicit/per_sweep.json

For each size: the bench's ring scenario (``ti_encircle.bench.engine.bench_config``: observers started
at 0, so the first steps are a transient with many sweeps) at dt = 1e-4, run for ``steps``
steps with the implicit scheme (fused kernel: the only launch it has; Newton-CG, the default,
and sweeps alone, ``implicit_solver: gauss_seidel``) and the explicit one
(fused loop, and per-step launches from 10^5 up), the engines alternating, median of
``--repeat`` (one run from 10^5 up). Reported: ms per step, the implicit solve's sweeps, Newton steps and CG iterations
per step (``SolverStats``), the implicit step's time per sweep (an upper bound: the step's other passes included), and the process's CPU time over
wall time (how many cores a run used).
"""

import argparse
import json
import os
import statistics
import time
from pathlib import Path

from ti_encircle.bench.engine import bench_config, machine_info, short_problem
from ti_encircle.config import load_config
from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.problem.build import build_problem
from ti_encircle.topology import build_topology

STEPS = {1000: 300, 100000: 3}  # an implicit step at 10^5 took 40 s here (load 5): 3 steps, 1 run


def problem(m, steps, scheme, solver="newton_cg"):
    raw = bench_config(m, "ring", steps)
    raw["integration"]["scheme"] = scheme
    raw["integration"]["implicit_solver"] = solver
    if scheme == "implicit":  # the bench fixes omega (explicit Euler never reads it); auto here
        raw["integration"]["implicit_omega"] = "auto"
    cfg = load_config(raw)
    return build_problem(cfg, build_topology(cfg))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,100000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps", type=int, default=None, help="steps per run (default: STEPS)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    report = {"machine": machine_info(), "load_1min_start": os.getloadavg()[0], "sizes": {}}
    for m in [int(float(s)) for s in args.sizes.split(",")]:
        steps = args.steps or STEPS.get(m, max(10, int(2e6 / m)))
        runs = {"implicit (fused)": (Engine(), problem(m, steps, "implicit")),
                "explicit, fused loop": (Engine(launch="fused_loop"), problem(m, steps, "explicit"))}
        if m <= 10000:  # sweeps alone need O(M^2) of them where the leader is heard by few
            runs["implicit, sweeps alone (fused)"] = (Engine(), problem(m, steps, "implicit", "gauss_seidel"))
        if m >= 100000:
            runs["explicit, per step"] = (Engine(launch="per_step"), problem(m, steps, "explicit"))
        for name, (eng, pb) in runs.items():  # compile / warm up on a small swarm (same kernels)
            eng.run(short_problem(problem(100, 2, pb.scheme), 2))
        logs = {name: [] for name in runs}
        solver = {}
        for _ in range(args.repeat if m < 100000 else 1):
            for name, (eng, pb) in runs.items():
                c0, t0 = time.process_time(), time.perf_counter()
                raw = eng.run_raw(pb)
                logs[name].append((time.perf_counter() - t0, time.process_time() - c0))
                if raw.solver is not None:
                    solver[name] = raw.solver
        rows = {}
        for name, log in logs.items():
            wall = statistics.median(w for w, _ in log)
            rows[name] = {"ms_per_step": wall / steps * 1e3,
                          "cpu_over_wall": sum(c for _, c in log) / sum(w for w, _ in log)}
        for name, sv in solver.items():
            sweeps = float(sv.sweeps_total[0]) / steps
            newton = float(sv.newton.newton_total[0]) / steps if sv.newton is not None else 0.0
            cg = float(sv.newton.cg_total[0]) / steps if sv.newton is not None else 0.0
            imp = rows[name]
            imp.update(sweeps_per_step=sweeps, newton_per_step=newton, cg_per_step=cg,
                       ms_per_sweep=imp["ms_per_step"] / sweeps if sweeps else None,
                       sweeps_max=int(sv.sweeps_max[0]),
                       unconverged_steps=int(sv.unconverged_steps[0]))
        for name in rows:
            rows[name]["over_explicit_fused"] = rows[name]["ms_per_step"] / rows["explicit, fused loop"]["ms_per_step"]
        report["sizes"][str(m)] = {"steps": steps, "runs": rows, "load_1min": os.getloadavg()[0]}
        print(f"M={m} steps={steps} load {os.getloadavg()[0]:.2f}")
        for name, r in rows.items():
            print(f"  {name:22s} " + " ".join(f"{k} {v:.4g}" for k, v in r.items() if isinstance(v, (int, float))),
                  flush=True)
    report["load_1min_end"] = os.getloadavg()[0]
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
