"""``ti-encircle bench --collisions``: the cost of proximity and of avoidance (issue #11).

For each size, the bench's case (:func:`ti_encircle.bench.engine.bench_config`: explicit Euler,
dt = 1e-4 s) is run in one process three ways, interleaved (off, proximity only, avoidance;
``--repeat`` rounds, the median reported): without proximity (the scenario as is), with
``vehicle: {radius: 0.1}`` (proximity measured every step, no push), and with
``safety: {radius: 0.4, gain: 1, damping: 3}`` (proximity, the push with its damping term in (21)
and the held integral of (20)), in each launch style the
engine has. The ratios of the step times, measured side by side, are the costs
(docs/collisions.md, "Cost").
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

__all__ = ["run_collision_bench", "collision_table", "VARIANTS"]

#: The three runs of a case: (name, vehicle radius or None, safety (radius, gain, damping) or None).
VARIANTS = (("off", None, None), ("proximity", 0.1, None), ("avoidance", 0.1, (0.4, 1.0, 3.0)))


def _spec(radius, safety):
    from .config import ProximitySpec

    if radius is None:
        return None
    if safety is None:
        return ProximitySpec(search_radius=2 * radius, collision_distance=2 * radius)
    ds, gain, damping = safety
    return ProximitySpec(search_radius=max(2 * radius, ds), collision_distance=2 * radius,
                         safety_radius=ds, gain=gain, max_accel=gain, avoid=True,
                         damping=damping, hold_integral=True)


def run_collision_bench(sizes, kind: str = "ring", repeat: int = 3, agent_steps: float = 2e6,
                        launches=("fused_loop", "per_step"), log=print) -> dict:
    """Time the three variants of each case; returns the report (``collisions.json``).

    Parameters
    ----------
    sizes : list of int
        Follower counts M.
    agent_steps : float
        Work per timed run (agent-steps); at least 5 steps.
    """
    from ...bench.engine import bench_config, machine_info, short_problem
    from ...config import load_config
    from ...backends.taichi.engine import Engine
    from ...problem.build import build_problem
    from ...topology import build_topology

    rows = []
    for m in sizes:
        n_steps = int(max(5, agent_steps / (m + 1)))
        cfg = load_config(bench_config(m, kind, n_steps))
        base = build_problem(cfg, build_topology(cfg))
        for launch in launches:
            probs = {name: replace(base, proximity=_spec(r, s)) for name, r, s in VARIANTS}
            engine = Engine(launch=launch)
            for p in probs.values():
                engine.run_raw(short_problem(p, 2))  # compile
            times = {name: [] for name in probs}
            for _ in range(repeat):  # interleaved: the machine's load hits all three alike
                for name, p in probs.items():
                    t0 = time.perf_counter()
                    engine.run_raw(p)
                    times[name].append(time.perf_counter() - t0)
            us = {name: statistics.median(v) / n_steps * 1e6 for name, v in times.items()}
            row = {"n_followers": m, "topology": kind, "launch": launch, "steps": n_steps,
                   "run_s": times, "us_per_step": us,
                   "proximity_over_off": us["proximity"] / us["off"],
                   "avoidance_over_off": us["avoidance"] / us["off"]}
            log(f"M = {m:,} {launch}: off {us['off']:.1f} us/step, proximity "
                f"{row['proximity_over_off']:.2f}x, avoidance {row['avoidance_over_off']:.2f}x")
            rows.append(row)
    return {"rows": rows, "variants": [v[0] for v in VARIANTS], "repeat": repeat,
            "machine": machine_info()}


def collision_table(report: dict) -> str:
    """``collisions.md``: one line per case and launch."""
    head = ("| M | launch | steps | off (µs/step) | proximity (µs/step) | avoidance (µs/step) | "
            "proximity / off | avoidance / off |\n|---:|---|---:|---:|---:|---:|---:|---:|\n")
    lines = [f"| {r['n_followers']:,} | {r['launch']} | {r['steps']} | {r['us_per_step']['off']:.1f} | "
             f"{r['us_per_step']['proximity']:.1f} | {r['us_per_step']['avoidance']:.1f} | "
             f"{r['proximity_over_off']:.2f} | {r['avoidance_over_off']:.2f} |"
             for r in report["rows"]]
    return head + "\n".join(lines) + "\n"
