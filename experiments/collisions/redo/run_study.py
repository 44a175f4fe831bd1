"""The collisions study redone (issue 26 item 5): seeded collision-free starts, slots 0.4 m apart,
none / potential / cbf x index / bearing, ensembles of seeds.

    PYTHONPATH=$PWD python experiments/collisions/redo/run_study.py --sizes 100 --out experiments/collisions/redo
    PYTHONPATH=$PWD python experiments/collisions/redo/figures.py experiments/collisions/redo

Every member starts from its own collision-free layout (``followers.init: {distribution:
jittered_grid, spacing: 0.6, jitter: 0.1, hole: 1.0}``, seed 1 + member through
``ensemble.perturb.follower_layout``: no two followers closer than 0.4 m = 4 radii at t = 0), the
leader 1.5 m outside the grid on its slot's side, the target at its centre moving at (0.5, 0.2) m/s, slots 0.4 m
apart (``controller.l: {slot_spacing: 0.4}``), ``vehicle.radius`` 0.1 m. Every follower is pinned
on a ring (lambda_min(H) = 1, so the observers settle within seconds and the study is about the
approach, not the consensus), uniform observer gains of 1, the paper's k1..k3 and sigma = 1,
explicit Euler at dt = 1 ms (the filter runs with the explicit scheme). Per member, as its single
run would report it: collision steps, closest approach, settling of both observers and the
formation, the filter's infeasible steps, deadlocks (followers still > 0.05 m off their slot at
t_final while moving less than 0.05 m/s relative to the target), and the wall time of the case.
Rows are appended to ``rows.jsonl`` as each case finishes (a rerun skips those there).
"""

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from ti_encircle.backends.taichi.engine import Engine
from ti_encircle.config import load_config
from ti_encircle.core.gains import fixed_time_bounds
from ti_encircle.problem.batch import batch_problem
from ti_encircle.problem.build import build_problem
from ti_encircle.problem.scheme_choice import choose_scheme
from ti_encircle.results.single import SimulationResult
from ti_encircle.topology import build_topology

SEEDS = {100: 50, 300: 20, 1000: 20}
HORIZON = {100: 40.0, 300: 50.0, 1000: 70.0}
SAFETY = {
    "none": None,
    "potential": {"radius": 0.3, "gain": 20.0, "damping": 20.0},
    "cbf": {"method": "cbf", "radius": 0.25, "max_accel": 5.0},
}
SLOTS = ("index", "bearing")
THETA0 = math.pi / 5  # the leader's slot angle, rad (controller.theta0)


def scenario(m: int, safety: str, slots: str, seeds: int, t_final: float) -> dict:
    half = 0.3 * math.sqrt(m)
    raw = {
        "model": {"r": 5.6956},
        "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2]},
        # the leader 1.5 m outside the grid on its own slot's side (theta0): a leader that must
        # cross the crowd to its slot drags it into a jam (docs/collisions.md, "Safety filter")
        "leader": {"p0": [(half + 1.5) * math.cos(THETA0), (half + 1.5) * math.sin(THETA0)]},
        "followers": {"count": m, "init": {"distribution": "jittered_grid", "spacing": 0.6,
                                           "jitter": 0.1, "hole": 1.0, "seed": 1}},
        "topology": {"kind": "ring", "pinned": {"first": m}},
        "observers": {"target": {"alpha": 1.0, "beta": 1.0},
                      "leader": {"gamma": 1.0, "kappa": 1.0}, "init": "zero"},
        "controller": {"l": {"slot_spacing": 0.4}, "theta0": THETA0, "k1": 2.0,
                       "k2": 3.0, "k3": 5.0, "sigma": 1.0, "slots": {"assign": slots}},
        "vehicle": {"radius": 0.1},
        "integration": {"scheme": "explicit", "dt": 1e-3, "t_final": t_final,
                        "record_interval": 100},
        "ensemble": {"size": seeds, "seed": 1, "perturb": {"follower_layout": True}},
        "output": {"dir": "out/collisions_redo"},
    }
    if SAFETY[safety] is not None:
        raw["safety"] = dict(SAFETY[safety])
    return raw


def _deadlocked(res) -> int:
    """Followers > 0.05 m off their slot at t_final, moving < 0.05 m/s relative to the target."""
    off = np.asarray(res.formation["distance_error"])[-1, 1:] > 0.05
    rel = np.hypot(*(np.asarray(res.agents)[-1, 1:, 2:4] - np.asarray(res.target)[-1, 2:4]).T)
    return int(np.count_nonzero(off & (rel < 0.05)))


def run_case(m: int, safety: str, slots: str, seeds: int, t_final: float) -> dict:
    cfg = load_config(scenario(m, safety, slots, seeds, t_final))
    topo = build_topology(cfg)
    choice = choose_scheme(cfg, topo)
    pb = batch_problem(build_problem(cfg, topo, scheme=choice.scheme), cfg.ensemble)
    t0 = time.perf_counter()
    eng = Engine(launch="auto")
    raw = eng.run_raw(pb)
    wall = time.perf_counter() - t0
    t1, t2 = fixed_time_bounds(cfg, topo)
    members = []
    for b in range(pb.batch):
        res = SimulationResult.from_raw(raw, member=b, config=cfg, topology=topo,
                                        n_steps=pb.n_steps, dt=pb.dt, t1_max=t1, t2_max=t2,
                                        wall_time={}, scheme_choice=choice)
        s = res.summary
        col = s.get("collisions") or {}
        filt = col.get("filter") or {}
        members.append({
            "collision_steps": int(col.get("steps", 0)),
            "closest": col.get("min_distance"),
            "first_collision": col.get("first_time"),
            "settling": dict(s["settling_time"]),
            "infeasible_steps": filt.get("infeasible_steps"),
            "max_relaxation": filt.get("max_relaxation"),
            "deadlocked": _deadlocked(res),
            "final_distance_error": s["final"]["distance_error_max"],
        })
    return {"m": m, "safety": safety, "slots": slots, "seeds": seeds, "t_final": t_final,
            "n_steps": pb.n_steps, "wall_s": wall, "compile_s": eng.compile_s,
            "load": os.getloadavg()[0], "members": members}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="100,300,1000")
    ap.add_argument("--safety", default="none,potential,cbf")
    ap.add_argument("--slots", default="index,bearing")
    ap.add_argument("--seeds", type=int, help="override the seeds per size")
    ap.add_argument("--t-final", type=float, help="override the horizon")
    ap.add_argument("--out", default="experiments/collisions/redo")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "rows.jsonl"
    done = set()
    if path.exists():
        done = {(r["m"], r["safety"], r["slots"]) for r in map(json.loads, path.read_text().splitlines())}
    for m in (int(x) for x in a.sizes.split(",")):
        for safety in a.safety.split(","):
            for slots in a.slots.split(","):
                if (m, safety, slots) in done:
                    continue
                row = run_case(m, safety, slots, a.seeds or SEEDS[m], a.t_final or HORIZON[m])
                with path.open("a") as fh:
                    fh.write(json.dumps(row) + "\n")
                mem = row["members"]
                free = sum(x["collision_steps"] == 0 for x in mem)
                form = [x["settling"].get("formation") for x in mem]
                print(f"M = {m:>5} {safety:<9} {slots:<8}: collision-free {free}/{len(mem)}, closest "
                      f"{min((x['closest'] for x in mem if x['closest'] is not None), default=math.inf):.3g} m, "
                      f"formation settled {sum(f is not None for f in form)}/{len(mem)} (median "
                      f"{np.median([f for f in form if f is not None]) if any(f is not None for f in form) else math.nan:.3g} s), "
                      f"deadlocked {sum(x['deadlocked'] > 0 for x in mem)}, wall {row['wall_s']:.0f} s, "
                      f"load {row['load']:.1f}", flush=True)


if __name__ == "__main__":
    main()
