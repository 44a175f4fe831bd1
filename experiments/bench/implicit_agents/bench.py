"""Issue 31, item 3: the implicit scheme parallel over agents, against the member-parallel kernel
and an explicit step of the same run, with 1 and 2 threads.

Run from the repository root, on a quiet machine (the script records the load)::

    python experiments/bench/implicit_agents/bench.py --sizes 10000,100000 \
        --out experiments/bench/implicit_agents/bench.json

The case of the issue: the bench's ring (``ti_encircle.bench.engine.bench_config``: followers
uniform in a box, floor(sqrt(M)) pinned evenly, gains 1, observers started at 0) at dt = 1e-3,
the first ``--steps`` steps (3) from that start. For each size and thread count (a fresh process
each: Taichi's thread count is fixed at its initialisation), in interleaved rounds: the explicit
scheme (default launch), the implicit scheme parallel over agents (forced at every size; the
default takes it from ``AGENTS_MIN_FOLLOWERS`` followers) and, with ``--members``, the
member-parallel kernel (forced, as before this change: the threshold for choosing between them). Reported per run: ms per step (median of
``--repeat``), CG iterations, Newton steps and residual evaluations per step, the process's CPU
over wall time.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path


def worker(m: int, steps: int, repeat: int, members: bool) -> dict:
    """One process: time the runs of size m (Taichi initialised with the threads asked)."""
    from ti_encircle.backends.taichi import implicit_agents
    from ti_encircle.backends.taichi.engine import Engine
    from ti_encircle.bench.engine import bench_config, short_problem
    from ti_encircle.config import load_config
    from ti_encircle.problem.build import build_problem
    from ti_encircle.topology import build_topology

    def problem(n, scheme):
        raw = bench_config(n, "ring", steps)
        raw["integration"].update(scheme=scheme, dt=1e-3, t_final=steps * 1e-3)
        cfg = load_config(raw)
        return build_problem(cfg, build_topology(cfg))

    # the agents-parallel steps forced at every size (the default takes them from
    # AGENTS_MIN_FOLLOWERS), the member kernel forced (as before this change)
    runs = {"explicit": ("explicit", 2), "implicit, over agents": ("implicit", 2)}
    if members:
        runs["implicit, over members (before)"] = ("implicit", 10 ** 9)
    eng = Engine()
    pbs = {name: problem(m, scheme) for name, (scheme, _) in runs.items()}
    for name, (scheme, thr) in runs.items():  # compile or load from the offline cache
        implicit_agents.AGENTS_MIN_FOLLOWERS = thr
        eng.run_raw(short_problem(problem(300, scheme), 2))
    logs = {name: [] for name in runs}
    solver = {}
    for _ in range(repeat):
        for name, (scheme, thr) in runs.items():
            implicit_agents.AGENTS_MIN_FOLLOWERS = thr
            c0, t0 = time.process_time(), time.perf_counter()
            raw = eng.run_raw(pbs[name])
            logs[name].append((time.perf_counter() - t0, time.process_time() - c0))
            if raw.solver is not None:
                sv = raw.solver
                solver[name] = {"cg_per_step": float(sv.newton.cg_total[0]) / steps,
                                "cg_max": int(sv.newton.cg_max[0]),
                                "newton_per_step": float(sv.newton.newton_total[0]) / steps,
                                "sweeps_per_step": float(sv.sweeps_total[0]) / steps,
                                "unconverged_steps": int(sv.unconverged_steps[0])}
    rows = {}
    for name, log in logs.items():
        rows[name] = {"ms_per_step": statistics.median(w for w, _ in log) / steps * 1e3,
                      "ms_per_step_all": [w / steps * 1e3 for w, _ in log],
                      "cpu_over_wall": sum(c for _, c in log) / sum(w for w, _ in log),
                      **solver.get(name, {})}
    for name in rows:
        rows[name]["over_explicit"] = rows[name]["ms_per_step"] / rows["explicit"]["ms_per_step"]
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--members", action="store_true", help="also time the member-parallel kernel")
    ap.add_argument("--out", default=None)
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        m, threads = (int(x) for x in args.worker.split(":"))
        from ti_encircle.backends.taichi.engine import ensure_taichi

        ensure_taichi("cpu", threads=threads)
        print(json.dumps(worker(m, args.steps, args.repeat, args.members)))
        return
    from ti_encircle.bench.engine import machine_info

    from ti_encircle.backends.taichi.implicit_agents import AGENTS_MIN_FOLLOWERS

    report = {"machine": machine_info(), "load_1min_start": os.getloadavg()[0],
              "steps": args.steps, "repeat": args.repeat,
              "agents_min_followers": AGENTS_MIN_FOLLOWERS, "sizes": {}}
    for m in [int(float(s)) for s in args.sizes.split(",")]:
        report["sizes"][str(m)] = {}
        for threads in [int(t) for t in args.threads.split(",")]:
            cmd = [sys.executable, __file__, "--worker", f"{m}:{threads}", "--steps",
                   str(args.steps), "--repeat", str(args.repeat)] + (["--members"] if args.members else [])
            load0 = os.getloadavg()[0]
            out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
            rows = json.loads(out.strip().splitlines()[-1])
            report["sizes"][str(m)][f"threads={threads}"] = {"load_1min_before": load0,
                                                             "load_1min_after": os.getloadavg()[0],
                                                             "runs": rows}
            print(f"M={m} threads={threads} load {load0:.2f} -> {os.getloadavg()[0]:.2f}", flush=True)
            for name, r in rows.items():
                print(f"  {name:34s} {r['ms_per_step']:10.2f} ms/step  {r['over_explicit']:7.2f}x explicit"
                      f"  cpu/wall {r['cpu_over_wall']:.2f}"
                      + (f"  cg/step {r['cg_per_step']:.1f} newton/step {r['newton_per_step']:.1f}"
                         if "cg_per_step" in r else ""), flush=True)
        per = report["sizes"][str(m)]
        if "threads=1" in per and "threads=2" in per:
            a = per["threads=1"]["runs"]["implicit, over agents"]["ms_per_step"]
            b = per["threads=2"]["runs"]["implicit, over agents"]["ms_per_step"]
            per["agents_speedup_2_over_1_threads"] = a / b
            print(f"  over agents, 2 threads against 1: {a / b:.2f}x", flush=True)
    report["load_1min_end"] = os.getloadavg()[0]
    if args.out:
        Path(args.out).write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
