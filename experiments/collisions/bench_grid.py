"""Micro-benchmark: the proximity grid's build + query per step, beside a paper step (issue #11).

Times :func:`ti_encircle.features.proximity.grid_kernels.proximity` (one step's grid build and query: closest pair,
collisions and repulsion) in both launch styles at N = 10^3, 10^4, 10^5 agents, on two layouts:

* ``bench_box``: the start of ``ti-encircle bench``'s case of that size (followers uniform in a box
  of half-width 2 sqrt(M): about one agent per 16 m^2, few neighbours);
* ``ring``: every agent on its slot of a ring with ``{slot_spacing: 0.4}`` (two neighbours at d_s),
  jittered by 5 cm (the crowded end state of a collision-aware run).

Search radius 0.4 m (d_s = 4 vehicle radii), collision distance 0.2 m. Beside it, in the same
process, the cost of one explicit step of the engine on that size's bench scenario (ring
topology), as ``ti-encircle bench`` times it. Not a test; run from the repository root:

    PYTHONPATH=$PWD python experiments/collisions/bench_grid.py --out experiments/collisions

The grid is timed with its arrays kept between calls (as the engine would), excluding compilation,
and built at every call: since the grid and its neighbour lists are reused while no agent has
moved half the skin (``backends/taichi/proximity.py``), this times a run's building steps; the
steps between builds cost what ``ti-encircle bench --collisions`` measures (docs/collisions.md,
"Cost"). The per-step engine timing uses the bench's own launch choice (fused loop at these
sizes). The recorded ``bench_grid.md`` predates the reuse (a build at every step).
"""


import argparse
import json
import math
import os
import statistics
import time
from pathlib import Path

import numpy as np


def _layout(kind: str, n_followers: int, rng) -> tuple[np.ndarray, np.ndarray]:
    n = n_followers + 1
    if kind == "bench_box":
        half = 2.0 * math.sqrt(n_followers)
        pos = rng.uniform(-half, half, (1, n, 2))
        pos[0, 0] = [-3.0, 2.0]
    else:
        l_m = n * 0.4 / (2 * math.pi)
        ang = 2 * math.pi * np.arange(n) / n
        pos = (l_m * np.stack([np.cos(ang), np.sin(ang)], -1) + rng.normal(0, 0.05, (n, 2)))[None]
    return pos, np.zeros((1, 2))


def time_grid(grid, pos, tgt, style: str, repeat: int) -> tuple[float, float]:
    """Median wall and process-CPU seconds of one build + query (workspace reused), after one
    untimed call. CPU time (all threads) is the steadier of the two on a shared machine."""
    from ti_encircle.features.proximity import grid_kernels as kernels

    ws = grid.allocate_workspace(pos.shape[0], pos.shape[1])
    kw = dict(search_radius=0.4, collision_distance=0.2, safety_radius=0.4, gain=1.0,
              style=style, workspace=ws)
    kernels.proximity(pos, tgt, **kw)
    wall, cpu = [], []
    for _ in range(repeat):
        ws["out"][:, grid.OUT.valid] = 0.0  # a build at every call
        c0, t0 = time.process_time(), time.perf_counter()
        kernels.proximity(pos, tgt, **kw)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu)


def make_inkernel_timer(grid):
    """A kernel running the fused style's build + query ``reps`` times in one launch: the grid's
    cost inside a fused time loop, without the per-call launch and host overhead of
    :func:`~ti_encircle.features.proximity.grid_kernels.proximity`."""
    import taichi as ti

    from ti_encircle.features.proximity.grid_query import func_proximity_member

    @ti.kernel
    def kernel_repeat_fused(pos: grid.pos_3, target: grid.tgt_2, prm: grid.f64_1,
                            bucket: grid.i32_2, counts: grid.i32_2, start: grid.i32_2,
                            order: grid.i32_2, ref: grid.f64_3, lists: grid.i32_2,
                            acc: grid.f64_3, out: grid.f64_2, reps: ti.i32):
        ti.loop_config(block_dim=1)
        for b in range(pos.shape[0]):
            for _ in range(reps):
                out[b, grid.OUT.valid] = 0.0  # a build at every repetition
                func_proximity_member(pos, target, prm, bucket, counts, start, order, ref, lists,
                                      acc, out, b)

    def timed(pos, tgt, reps: int) -> tuple[float, float]:
        n = pos.shape[1]
        ws = {**grid.allocate_workspace(pos.shape[0], n), **grid.allocate_lists(pos.shape[0], n)}
        prm = grid.pack_params(n, search_radius=0.4, collision_distance=0.2, safety_radius=0.4,
                               gain=1.0)
        args = (pos, tgt, prm, ws["bucket"], ws["counts"], ws["start"], ws["order"], ws["spos"],
                ws["lists"], ws["acc"], ws["out"])
        kernel_repeat_fused(*args, 1)
        c0, t0 = time.process_time(), time.perf_counter()
        kernel_repeat_fused(*args, reps)
        return (time.perf_counter() - t0) / reps, (time.process_time() - c0) / reps

    return timed


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="1000,10000,100000", help="follower counts M")
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--no-engine", action="store_true", help="skip the engine step timing")
    p.add_argument("--out", default=None, help="folder for bench_grid.json / bench_grid.md")
    args = p.parse_args(argv)

    from ti_encircle.backends.taichi.engine import ensure_taichi  # the one place this script names the engine

    ensure_taichi("cpu")
    from ti_encircle.bench import engine as tb
    from ti_encircle.features.proximity import grid

    rng = np.random.default_rng(0)
    inkernel = make_inkernel_timer(grid)
    rows = []
    bw = tb.copy_bandwidth() if not args.no_engine else None
    for m in [int(s) for s in args.sizes.split(",")]:
        row = {"n_followers": m, "n_agents": m + 1}
        for kind in ("bench_box", "ring"):
            pos, tgt = _layout(kind, m, rng)
            for style in ("per_step", "fused"):
                wall, cpu = time_grid(grid, pos, tgt, style, args.repeat)
                row[f"{kind}_{style}_us"] = wall * 1e6
                row[f"{kind}_{style}_cpu_us"] = cpu * 1e6
            wall, cpu = inkernel(pos, tgt, max(3, int(2e6 // (m + 1))))
            row[f"{kind}_inkernel_us"] = wall * 1e6
            row[f"{kind}_inkernel_cpu_us"] = cpu * 1e6
        if not args.no_engine:
            case = tb.bench_case(m, "ring", 3, 2e7, 3.0, False, bw)
            row["engine_step_us"] = case["taichi"]["us_per_step"]
            row["engine_launch"] = case["launch"]
            row["engine_steps_timed"] = case["taichi"]["steps"]
            row["load_1min"] = os.getloadavg()[0]
        rows.append(row)
        print(json.dumps(row))
    report = {"machine": tb.machine_info(), "search_radius_m": 0.4, "repeat": args.repeat,
              "rows": rows}
    lines = ["Wall µs per step (process CPU µs in brackets), median of "
             f"{args.repeat}; load average (1 min) at each engine timing in the last column.", "",
             "| M | grid per_step, bench_box | grid fused, bench_box | grid in-kernel, bench_box "
             "| grid per_step, ring | grid fused, ring | grid in-kernel, ring "
             "| engine step (launch) | grid in-kernel / step (ring) | load |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]

    def cell(r, key):
        return f"{r[key + '_us']:.4g} ({r[key + '_cpu_us']:.4g})"

    for r in rows:
        eng = r.get("engine_step_us")
        ratio = f"{r['ring_inkernel_us'] / eng:.2f}" if eng else "-"
        eng_s = f"{eng:.4g} ({r['engine_launch']})" if eng else "-"
        lines.append(f"| {r['n_followers']:,} | {cell(r, 'bench_box_per_step')} | "
                     f"{cell(r, 'bench_box_fused')} | {cell(r, 'bench_box_inkernel')} | "
                     f"{cell(r, 'ring_per_step')} | {cell(r, 'ring_fused')} | "
                     f"{cell(r, 'ring_inkernel')} | {eng_s} | {ratio} | "
                     f"{r.get('load_1min', float('nan')):.1f} |")
    table = "\n".join(lines)
    print(table)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench_grid.json").write_text(json.dumps(report, indent=1) + "\n")
        (out / "bench_grid.md").write_text(table + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
