"""Issue 18: is "within 2x of the single-pass bandwidth floor at 10^6" reachable on this CPU?

Run from the repository root, one process per thread count (Taichi's ``cpu_max_num_threads`` is
fixed at ``ti.init``)::

    python experiments/bench/roofline/roofline.py --threads 1 --out experiments/bench/roofline/threads1.json
    python experiments/bench/roofline/roofline.py --threads 2 --out experiments/bench/roofline/threads2.json

For each size (default 10^5 and 10^6 followers on a ring, the bench's scenario) it measures, the
kernels interleaved round by round (median of ``--repeat`` launches each; kernels in
``kernels.py``): the copy bandwidth (``ti_encircle.bench.engine.copy_bandwidth``, as the bench); the
streaming kernels (rows, rows + the per-agent coefficients, struct-of-arrays, rows in float32);
the engine's per-step body in rows and in struct-of-arrays form; the observer stage alone in
both layouts; the engine's per-agent arithmetic on a cache-resident state. It checks that the two
layouts give bit-identical states and statistics. Times are of the kernel launch alone
(``ti.sync()`` after), the process's CPU time over wall time beside each.
"""

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from ti_encircle.bench.engine import (BYTES_PER_AGENT_STEP, bench_config, copy_bandwidth,  # noqa: E402
                                      machine_info)
from ti_encircle.backends.taichi.engine import ensure_taichi  # noqa: E402


def problem(m):
    from ti_encircle.backends.taichi import layout as L
    from ti_encircle.backends.taichi.schemes import RunBuffers
    from ti_encircle.config import load_config
    from ti_encircle.problem.build import build_problem
    from ti_encircle.topology import build_topology

    cfg = load_config(bench_config(m, "ring", 10))
    pb = build_problem(cfg, build_topology(cfg))
    buf = RunBuffers(pb)
    buf.ctrl[L.CTRL.sub_n] = 1
    buf.ctrl[L.CTRL.first] = 1
    buf.ctrl[L.CTRL.k_start] = 1  # not a recorded step: nothing recorded
    buf.ctrl[L.CTRL.n_steps] = 10**9
    buf.ctrl[L.CTRL.rec_interval] = 10**9
    return pb, buf


def timed(fn, log):
    import taichi as ti

    ti.sync()
    c0, t0 = time.process_time(), time.perf_counter()
    fn()
    ti.sync()
    log.append((time.perf_counter() - t0, time.process_time() - c0))


def summary(log, agents, bytes_per_agent, floor_s):
    wall = [w for w, _ in log]
    med = statistics.median(wall)
    row = {"ms": med * 1e3, "ms_min": min(wall) * 1e3, "ns_per_agent_step": med / agents * 1e9,
           "cpu_over_wall": sum(c for _, c in log) / sum(wall), "over_floor": med / floor_s}
    if bytes_per_agent:
        row["gb_s"] = bytes_per_agent * agents / med / 1e9
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, required=True)
    ap.add_argument("--sizes", default="100000,1000000")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    ensure_taichi(threads=args.threads)
    import taichi as ti

    ti.set_logging_level(ti.ERROR)  # the f32 stream's "may lose precision" stores are meant
    import kernels as K
    from ti_encircle.backends.taichi import layout as L

    report = {"machine": machine_info(), "threads": args.threads, "repeat": args.repeat,
              "load_1min_start": os.getloadavg()[0], "sizes": {}}
    bw = copy_bandwidth()
    report["copy_bandwidth_gb_s"] = bw / 1e9
    # the cache-resident state: 16 members of a ring of 31 followers (about 250 KB in all)
    pbs, bs = problem(31)
    n_mem = 16
    tile = lambda a: np.ascontiguousarray(np.repeat(a, n_mem, axis=0))  # noqa: E731
    small = dict(src=tile(bs.state_a), dst=tile(bs.state_b), tsrc=tile(bs.target_a),
                 tdst=tile(bs.target_b), params=tile(bs.params), lo=tile(bs.leader_offset),
                 stats=np.zeros((n_mem, L.STATS.width)))
    h = 1e-4
    for m in [int(float(s)) for s in args.sizes.split(",")]:
        pb, buf = problem(m)
        n = pb.n_agents
        floor_s = BYTES_PER_AGENT_STEP * n / bw
        src, dst = buf.state_a, buf.state_b  # (1, N, 20)
        src_s = np.ascontiguousarray(src.transpose(0, 2, 1))  # (1, 20, N)
        dst_s = np.zeros_like(src_s)
        src32, dst32 = src[0].astype(np.float32), np.zeros((n, 20), np.float32)
        params2 = np.ascontiguousarray(buf.params[0])
        rest = buf.args(src, dst, buf.target_a, buf.target_b)[4:] + (buf.man, buf.rec_comp)
        st = buf.stats

        def step(s, d, soa):
            st[:, L.STATS.rho] = st[:, L.STATS.max_et2] = st[:, L.STATS.max_el2] = st[:, L.STATS.bad] = 0.0
            K.k_step_layout(s, d, buf.target_a, buf.target_b, *rest, soa)

        def observers(s, d, soa):
            K.k_observer_stage(s, d, buf.target_a, buf.params, buf.indptr, buf.indices, buf.a0,
                               buf.scal, st, h, soa)

        def cached():
            K.k_compute_cached(n, small["src"], small["dst"], small["tsrc"], small["tdst"],
                               small["params"], small["lo"], bs.indptr, bs.indices, bs.a0, bs.scal,
                               small["stats"], bs.rec_target, bs.rec_agents, bs.rec_u, bs.rec_s,
                               bs.rec_terr, bs.rec_lerr, bs.man, bs.rec_comp, h)

        cases = {
            "stream rows (20 f64 in, 20 out)": (lambda: K.k_stream_rows(src[0], dst[0], 1.0000001), 320),
            "stream rows + coefficients (+18 f64 in)": (lambda: K.k_stream_rows_params(src[0], dst[0], params2, 1.0000001), 464),
            "stream struct-of-arrays": (lambda: K.k_stream_soa(src_s[0], dst_s[0], 1.0000001), 320),
            "stream rows f32 (20 f32 in, 20 out)": (lambda: K.k_stream_rows(src32, dst32, 1.0000001), 160),
            "engine step, rows": (lambda: step(src, dst, False), 320),
            "engine step, struct-of-arrays": (lambda: step(src_s, dst_s, True), 320),
            "observer stage, rows": (lambda: observers(src, dst, False), 192),
            "observer stage, struct-of-arrays": (lambda: observers(src_s, dst_s, True), 192),
            "engine arithmetic, cache-resident state": (cached, 0),
        }
        t_compile = {}
        for name, (fn, _) in cases.items():  # compile (or load from the offline cache), warm up
            t0 = time.perf_counter()
            fn()
            t_compile[name] = time.perf_counter() - t0
        # bit-identical layouts: one step from the same state, into cleared buffers (the step
        # leaves the leader's observer columns as they were)
        dst[:] = 0.0
        dst_s[:] = 0.0
        step(src, dst, False)
        stats_rows = st.copy()
        step(src_s, dst_s, True)
        same_step = bool(np.array_equal(dst, dst_s.transpose(0, 2, 1)) and np.array_equal(stats_rows, st))
        observers(src, dst, False)
        observers(src_s, dst_s, True)
        same_obs = bool(np.array_equal(dst, dst_s.transpose(0, 2, 1)))
        logs = {name: [] for name in cases}
        for _ in range(args.repeat):
            for name, (fn, _) in cases.items():
                timed(fn, logs[name])
        rows = {name: summary(logs[name], n, nbytes, floor_s) for name, (_, nbytes) in cases.items()}
        for name in rows:
            rows[name]["first_launch_s"] = t_compile[name]
        report["sizes"][str(m)] = {
            "agents": n, "floor_ms": floor_s * 1e3, "floor_ns_per_agent_step": floor_s / n * 1e9,
            "layouts_bit_identical": {"engine step": same_step, "observer stage": same_obs},
            "kernels": rows, "load_1min": os.getloadavg()[0]}
        print(f"M={m} threads={args.threads} floor {floor_s * 1e3:.2f} ms (copy {bw / 1e9:.1f} GB/s) "
              f"bit-identical step {same_step} observers {same_obs} load {os.getloadavg()[0]:.2f}")
        for name, r in rows.items():
            print(f"  {name:42s} {r['ms']:9.2f} ms  {r['ns_per_agent_step']:7.1f} ns/agent  "
                  f"{r['over_floor']:5.2f}x floor  cpu/wall {r['cpu_over_wall']:.2f}"
                  + (f"  {r['gb_s']:.1f} GB/s" if "gb_s" in r else ""), flush=True)
        del src_s, dst_s, src32, dst32, buf
    report["load_1min_end"] = os.getloadavg()[0]
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
