"""A/B of the plug-in change (issue #25): one case, one process, on the tree on PYTHONPATH.

    python ab.py speed CASE REPEATS      µs per step (median of REPEATS runs after a warm-up run)
    python ab.py compile CASE            seconds of the first launch (run with
                                         TI_OFFLINE_CACHE_FILE_PATH set to an empty folder: a
                                         fresh compile of CASE's kernel instance)

Works on the trees before the change (module paths ti_encircle.engine, ...) and after it
(ti_encircle.backends.taichi.engine, ...). ``driver.sh`` runs both trees interleaved.
"""

import statistics
import sys
import time

try:  # after the change
    from ti_encircle.backends.taichi.engine import Engine
    from ti_encircle.bench.engine import bench_config
    from ti_encircle.problem.batch import batch_problem
    from ti_encircle.problem.build import build_problem
except ImportError:  # before it
    from ti_encircle.bench import bench_config
    from ti_encircle.engine import Engine
    from ti_encircle.ensemble import batch_problem
    from ti_encircle.problem import build_problem
from ti_encircle.config import load_config
from ti_encircle.topology import build_topology

P = "configs/paper.yaml"
PLAIN = ["integration.scheme=explicit", "output.observer_components=false"]
#: feature cases: overrides on the bench's ring of 1,000 followers (explicit, fused)
FEATURES = {
    "proximity": ["vehicle={radius: 0.05}", "safety={radius: 0.2, gain: 2.0}"],
    "communication": ["communication={noise: {std: 0.001, seed: 3}, delay: 0.002, "
                      "loss: {model: bernoulli, p: 0.2, seed: 4}}"],
    "target_input": ["target.input={sinusoid: {amplitude: [0.1, 0.05], omega: 1.0}}"],
    "rotation": ["controller.omega=0.15"],
    "leader_feedforward": ["controller.leader_feedforward=true"],
    "observer_components": ["output.observer_components=true"],
    "disturbance": ["disturbance={kind: random, bound: 0.3, seed: 5}"],
}


def problem(raw, overrides=(), members=None):
    cfg = load_config(raw, list(overrides))
    pb = build_problem(cfg, build_topology(cfg))
    if members:
        cfg = load_config(raw, list(overrides) + [f"ensemble={{size: {members}, seed: 1}}"])
        pb = batch_problem(build_problem(cfg, build_topology(cfg)), cfg.ensemble)
    return pb


def case(name):
    """(problem, launch) of a case name."""
    if name == "paper5":
        return problem(P, PLAIN + ["integration.t_final=10", "integration.dt=1e-4",
                                   "integration.record_interval=100000"]), "fused_loop"
    if name == "ens1024":
        return problem(P, PLAIN + ["integration.t_final=1", "integration.record_interval=1000"],
                       members=1024), "fused_loop"
    if name.startswith("implicit"):  # implicit, implicit:proximity, implicit10:proximity (10 s)
        extra = FEATURES[name.split(":")[1]] if ":" in name else []
        t_final = 10 if name.startswith("implicit10") else 1
        return problem(P, ["integration.scheme=implicit", f"integration.t_final={t_final}",
                           "output.observer_components=false"] + extra), "fused_loop"
    if name.startswith("ring"):  # ring1000, ring100000, ring100000ps
        m = int(name[4:].rstrip("ps"))
        launch = "per_step" if name.endswith("ps") else "auto"
        return problem(bench_config(m, "ring", max(1, int(5e6 / (m + 1))))), launch
    feat = FEATURES[name.split(":")[0]]
    raw = bench_config(1000, "ring", 2000)
    launch = "per_step" if name.endswith(":ps") else "fused_loop"
    return problem(raw, feat), launch


def main():
    mode, name = sys.argv[1], sys.argv[2]
    pb, launch = case(name)
    e = Engine(launch=launch)
    t0 = time.perf_counter()
    e.run(pb)
    first = time.perf_counter() - t0
    if mode == "compile":
        print(name, f"compile_s {e.compile_s:.2f} first_launch_s {first:.2f}")
        return
    ts = []
    for _ in range(int(sys.argv[3])):
        t0 = time.perf_counter()
        e.run(pb)
        ts.append((time.perf_counter() - t0) / pb.n_steps * 1e6)
    print(name, "us/step", round(statistics.median(ts), 3), "min", round(min(ts), 3))


if __name__ == "__main__":
    main()
