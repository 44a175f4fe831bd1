"""``ti-encircle bench --peer numba``: the engine against an independent Numba implementation.

Each case (a ring of M followers, or B members of the paper scenario) is built once; the engine
and the peer (:mod:`.peer_numba`) are compiled first (compile time apart), then run
``--repeat`` times each, interleaved (engine, peer, peer, engine, ...), so that both see the
same load on a shared machine. The median per backend is reported with the throughput ratio
(engine over peer), the engine's time over the single-pass bandwidth floor, the 1-minute load
average during the case, and the largest difference between the two final states (the two
implementations compute the same explicit step; at float64 it is 0 or a few ulps).
"""

from __future__ import annotations

import math
import os
import statistics
import time

import numpy as np

from .engine import BYTES_PER_AGENT_STEP, bench_config, short_problem

#: Members of the paper scenario in the ensemble case (``--members``).
DEFAULT_MEMBERS = 1024


def _load() -> float:
    """The 1-minute load average (the machine may be shared)."""
    try:
        return os.getloadavg()[0]
    except OSError:  # pragma: no cover - not on Linux
        return float("nan")


def _interleaved(run_engine, run_peer, repeat: int) -> tuple[dict, dict, list[float]]:
    """Wall and CPU (all threads of the process) seconds of ``repeat`` runs of each, alternating
    which goes first; and the loads seen."""
    te, tp, loads = {"wall": [], "cpu": []}, {"wall": [], "cpu": []}, []
    for i in range(repeat):
        order = (("e", run_engine), ("p", run_peer)) if i % 2 == 0 else (("p", run_peer), ("e", run_engine))
        for who, fn in order:
            c0 = time.process_time()
            t0 = time.perf_counter()
            fn()
            rec = te if who == "e" else tp
            rec["wall"].append(time.perf_counter() - t0)
            rec["cpu"].append(time.process_time() - c0)
        loads.append(_load())
    return te, tp, loads


def peer_case(problem, label: str, repeat: int, launch: str, precision: str, bandwidth: float) -> dict:
    """Time one problem on the engine and the Numba peer, interleaved. Returns one report row."""
    from ..backends.taichi.engine import Engine, choose_launch
    from .peer_numba import run_peer

    engine = Engine(launch=launch, precision=precision)
    t0 = time.perf_counter()
    engine.run(short_problem(problem, 2))
    engine_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_peer(short_problem(problem, 2))
    peer_compile = time.perf_counter() - t0
    out = {}

    def run_e():
        out["e"] = engine.run(problem)

    def run_p():
        out["p"] = run_peer(problem)

    te, tp, loads = _interleaved(run_e, run_p, repeat)
    fe = np.asarray(out["e"]["final_state"]).reshape(problem.batch, problem.n_agents, -1)
    fp = out["p"]["final_state"]
    diff = float(np.max(np.abs(fe - fp)) / max(1e-300, float(np.max(np.abs(fp)))))
    agent_steps = problem.batch * problem.n_agents * problem.n_steps
    e_med, p_med = statistics.median(te["wall"]), statistics.median(tp["wall"])
    bytes_per = BYTES_PER_AGENT_STEP * (0.5 if precision == "f32" else 1.0)
    floor_s = bytes_per * problem.batch * problem.n_agents / bandwidth
    return {
        "case": label, "n_followers": problem.n_followers, "batch": problem.batch,
        "steps": problem.n_steps, "launch": choose_launch(problem, launch), "precision": precision,
        "engine": {"compile_s": engine_compile, "run_s": te["wall"], "cpu_s": te["cpu"],
                   "s_per_step": e_med / problem.n_steps, "agent_steps_per_s": agent_steps / e_med,
                   "cpu_over_wall": sum(te["cpu"]) / sum(te["wall"])},
        "peer": {"compile_s": peer_compile, "run_s": tp["wall"], "cpu_s": tp["cpu"],
                 "s_per_step": p_med / problem.n_steps, "agent_steps_per_s": agent_steps / p_med,
                 "cpu_over_wall": sum(tp["cpu"]) / sum(tp["wall"])},
        "engine_over_peer": p_med / e_med,
        "engine_over_floor": (e_med / problem.n_steps) / floor_s,
        "load_1min": loads,
        "final_state_max_rel_diff": diff,
    }


def ring_problem(n_followers: int, agent_steps: float, kind: str = "ring"):
    """The bench scenario of :func:`.engine.bench_config` as a Problem."""
    from ..config import load_config
    from ..problem.build import build_problem
    from ..topology import build_topology

    n_steps = int(max(20, min(300_000, agent_steps / (n_followers + 1))))
    cfg = load_config(bench_config(n_followers, kind, n_steps))
    return build_problem(cfg, build_topology(cfg))


def members_problem(size: int, agent_steps: float):
    """``size`` members of the paper scenario (observer errors 1 cm to 1 m) as one batch."""
    from ..config import load_config
    from ..problem.batch import batch_problem
    from ..problem.build import build_problem
    from ..topology import build_topology

    n_steps = int(max(20, min(100_000, agent_steps / (5 * size))))
    over = [f"ensemble={{size: {size}, seed: 1, perturb: {{observer_error: [0.01, 1.0]}}}}"]
    cfg = load_config(bench_config(4, "ring", n_steps), over)
    return batch_problem(build_problem(cfg, build_topology(cfg)), cfg.ensemble)


def run_peer_bench(sizes, members: int, repeat: int, agent_steps: float, launch: str = "auto",
                   precision: str = "f64", threads: int | None = None, kind: str = "ring",
                   log=print) -> dict:
    """Every size (one swarm each) and the ensemble case; returns the report (``peer.json``)."""
    from .engine import copy_bandwidth, machine_info
    from ..backends.taichi.engine import ensure_taichi
    from .peer_numba import numba_version

    ensure_taichi("cpu", threads)
    if threads is not None:
        import numba

        numba.set_num_threads(int(threads))
    bw = copy_bandwidth()
    report = {"machine": {**machine_info(), "numba": numba_version()}, "copy_bandwidth_gb_s": bw / 1e9,
              "repeat": repeat, "threads": threads or os.cpu_count(), "load_1min_start": _load(),
              "cases": []}
    cases = [(f"{kind} M={m:,}", lambda m=m: ring_problem(m, agent_steps, kind)) for m in sizes]
    if members:
        cases.append((f"paper x {members:,} members", lambda: members_problem(members, agent_steps)))
    for label, make in cases:
        row = peer_case(make(), label, repeat, launch, precision, bw)
        report["cases"].append(row)
        log(f"{label:>28}: engine {row['engine']['s_per_step'] * 1e6:.4g} µs/step ({row['launch']}), "
            f"Numba {row['peer']['s_per_step'] * 1e6:.4g} µs/step, engine/Numba {row['engine_over_peer']:.2f}x "
            f"(load {statistics.median(row['load_1min']):.1f})")
    return report


def peer_table(report: dict) -> str:
    """The peer report as a Markdown table."""
    m = report["machine"]
    lines = [
        f"Machine: {m['cpu']}, {m['cores']} cores ({report['threads']} threads used); taichi "
        f"{m['taichi']}, numba {m['numba']}, python {m['python']}. Copy bandwidth "
        f"{report['copy_bandwidth_gb_s']:.1f} GB/s. Median of {report['repeat']} interleaved runs "
        "each. Explicit scheme, dt = 1e-4. Load: the 1-minute load average during the case.",
        "",
        "| case | launch | precision | engine µs/step | Numba µs/step | engine / Numba | "
        "engine agent-steps/s | engine / bandwidth floor | CPU/wall engine, Numba | load | max rel. diff |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in report["cases"]:
        lines.append(
            f"| {r['case']} | {r['launch']} | {r['precision']} | {r['engine']['s_per_step'] * 1e6:.4g} | "
            f"{r['peer']['s_per_step'] * 1e6:.4g} | {r['engine_over_peer']:.2f}x | "
            f"{r['engine']['agent_steps_per_s']:.3g} | {r['engine_over_floor']:.2f} | "
            f"{r['engine']['cpu_over_wall']:.2f}, {r['peer']['cpu_over_wall']:.2f} | "
            f"{statistics.median(r['load_1min']):.1f} | {r['final_state_max_rel_diff']:.1e} |")
    return "\n".join(lines) + "\n"


def check_peer_args(args) -> None:
    """Refuse bad ``--peer`` options before anything runs (ConfigError naming the option)."""
    from ..errors import ConfigError

    errs = []
    if args.members is not None and args.members < 0:
        errs.append(f"--members: must be >= 0 (0: no ensemble case), got {args.members}")
    if args.threads is not None and args.threads < 1:
        errs.append(f"--threads: must be >= 1, got {args.threads}")
    if errs:
        raise ConfigError(errs)
    if not math.isfinite(args.agent_steps) or args.agent_steps <= 0:
        raise ConfigError([f"--agent-steps: must be > 0, got {args.agent_steps}"])
