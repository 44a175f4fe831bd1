"""A/B of one code tree (the one on PYTHONPATH) for the double-buffer change (issue 18).

python ab.py compile LABEL            first launch of the fused explicit kernel (and the per-step
                                      one), in seconds: run with TI_OFFLINE_CACHE_FILE_PATH set to
                                      an empty folder for a fresh compile (the paper scenario: the
                                      plain instance on this branch)
python ab.py compile_full LABEL       the same with proximity measured (the full instance)
python ab.py speed LABEL REPEATS [M [full]]  the 5-agent paper scenario, 100,000 steps (or the
                                      bench's ring of M followers, 5e6 agent-steps): µs/step
                                      median; "full": M = 4 with proximity measured
A LABEL ending in "cfgoff" ("cfgon") compiles the explicit kernels without (with) Taichi's CFG
optimisation, whatever the tree's own setting.

python ab.py arrays LABEL OUT.npz     every array of a set of runs (features on and off, both
                                      launches, f32, an ensemble) into OUT.npz, for np.array_equal
"""

import statistics
import sys
import time

import numpy as np

from ti_encircle.config import load_config
from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.problem.batch import batch_problem
from ti_encircle.problem.build import build_problem
from ti_encircle.config.scenarios import crowded_start
from ti_encircle.topology import build_topology

ARRAYS = ("target", "agents", "u", "s", "target_obs_error", "leader_obs_error", "final_state",
          "final_target")


def problem(raw_or_path, overrides=()):
    cfg = load_config(raw_or_path, list(overrides))
    pb = build_problem(cfg, build_topology(cfg))
    if cfg.ensemble is not None:
        pb = batch_problem(pb, cfg.ensemble)
    return pb


def crowded(t_final=1.0):
    """60 followers in a 3 m box (the collision tests' start), safety push on."""
    return crowded_start(t_final=t_final, scheme="explicit", safety={"radius": 0.3, "gain": 2.0})


P = "configs/paper.yaml"
E = ["integration.scheme=explicit"]
CASES = {
    "paper": (P, E),
    "paper_f32": (P, E + ["integration.precision=f32"]),
    "paper_components": (P, E + ["integration.t_final=5", "output.observer_components=true"]),
    "comm": (P, E + ["integration.t_final=2", "integration.dt=1e-3",
                     "communication={noise: {std: {p: 0.02, v: 0.01, a: 0.005}, seed: 11}, "
                     "loss: {model: bernoulli, p: 0.25, seed: 5}, delay: 0.003}"]),
    "maneuver": (P, E + ["integration.t_final=2",
                         "target.input={sinusoid: {amplitude: [0.1, 0.05], omega: 1.0}}",
                         "controller.omega=0.15"]),
    "ensemble": (P, E + ["integration.t_final=2", "ensemble={size: 6, seed: 2, perturb: "
                         "{observer_error: [0.01, 1000.0], follower_offset: 0.5}}"]),
    "crowded": (None, ()),
    "implicit": (P, ["integration.scheme=implicit", "integration.t_final=3"]),
}


def main():
    mode, label = sys.argv[1], sys.argv[2]
    if label.endswith("cfgoff"):  # this tree's explicit kernels without the CFG optimisation
        from ti_encircle.backends.taichi import implicit, schemes

        schemes.ExplicitScheme.compile_settings = lambda self: implicit.compile_settings()
    elif label.endswith("cfgon"):  # ... with it (Taichi's default)
        import contextlib

        from ti_encircle.backends.taichi import schemes

        schemes.ExplicitScheme.compile_settings = lambda self: contextlib.nullcontext()
    if mode in ("compile", "compile_full"):  # the plain instance / the full one (proximity on)
        pb = problem(P, E + ["integration.t_final=0.01"]
                     + (["vehicle.radius=0.1"] if mode == "compile_full" else []))
        e = Engine(launch="fused_loop")
        e.run(pb)
        fused = e.compile_s
        e = Engine(launch="per_step")
        e.run(pb)
        print(label, f"compile fused {fused:.1f} s per_step {e.compile_s:.1f} s")
    elif mode == "speed":
        m = int(sys.argv[4]) if len(sys.argv) > 4 else 4
        full = sys.argv[5:] == ["full"]  # with proximity measured: the full instance
        if m == 4:
            pb = problem(P, E + ["integration.t_final=10", "integration.dt=1e-4",
                                 "integration.record_interval=100000"]
                         + (["vehicle.radius=0.1"] if full else []))
        else:  # the bench's swarm of m followers on a ring, 5e6 agent-steps
            from ti_encircle.bench.engine import bench_config

            pb = problem(bench_config(m, "ring", max(1, int(5e6 / (m + 1)))))
        e = Engine(launch="fused_loop")
        e.run(pb)
        ts, cs = [], []
        for _ in range(int(sys.argv[3])):
            t0, c0 = time.perf_counter(), time.process_time()
            e.run(pb)
            ts.append((time.perf_counter() - t0) / pb.n_steps * 1e6)
            cs.append((time.process_time() - c0) / pb.n_steps * 1e6)
        print(label, f"M={m} us/step median wall", round(statistics.median(ts), 3), "cpu",
              round(statistics.median(cs), 3), "min wall", round(min(ts), 3))
    elif mode == "arrays":
        out = {}
        for name, (src, ov) in CASES.items():
            pb = problem(crowded() if src is None else src, ov)
            launches = ["fused_loop"] if "implicit" in name else ["fused_loop", "per_step"]
            for launch in launches:
                if launch == "per_step" and pb.batch > 1:
                    continue
                raw = Engine(launch=launch, precision="f32" if "f32" in name else "f64").run_raw(pb)
                for k in ARRAYS:
                    out[f"{name}/{launch}/{k}"] = np.asarray(getattr(raw, k))
                st = raw.stats
                for k in ("last_exceed_target", "last_exceed_leader", "peak_abs_u",
                          "substeps_total", "substeps_max"):
                    out[f"{name}/{launch}/stats.{k}"] = np.asarray(getattr(st, k))
        np.savez(sys.argv[3], **out)
        print(label, "arrays", len(out))


if __name__ == "__main__":
    main()
