"""integration.precision: f32 against f64, on the current kernels.

Run from the repository root: ``python experiments/precision/precision.py [--no-ring]`` (writes
``experiments/precision/precision.json``; ``--no-ring`` leaves out the ring of 1,000, the only
slow case). Every case runs the explicit scheme (f32 is refused for the implicit one) at f64 and
at f32 in one process. For each: the settling times, the explicit chattering band (the largest
observer error over the last second of the run), the largest difference of the recorded
positions and of the target's recorded position from the f64 run, the final distance error,
the largest magnitude of any state entry (m, m/s, m/s^2) and float32's spacing there
(``np.spacing``), which is what the implicit solve's tolerance ``implicit_tol`` would have to be
compared with.

Cases: the paper scenario at dt = 1e-4 (the issue's "settling times within 1 %") and at dt =
1e-5; and the paper scenario with its observers started 10 m from the truth, shifted so that
every position lies about 0, 1e3 or 1e4 m from the origin (the dynamics are translation
invariant: at f64 the shift changes nothing but rounding; at f32 the Euler increment of a
position, dt |v|, meets float32's spacing at |p|).
"""

import argparse
import copy
import json
import os
import time
from pathlib import Path

import numpy as np
import yaml

from ti_encircle import simulate
from ti_encircle.bench.engine import machine_info

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
PAPER = yaml.safe_load((ROOT / "configs" / "paper.yaml").read_text())
PAPER["output"] = {"observer_components": False}
EXPLICIT = {"scheme": "explicit", "dt": 1e-4, "record_interval": 100}
RING = {
    "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2]},
    "leader": {"p0": [-3.0, 2.0]},
    "followers": {"count": 1000, "init": {"distribution": "uniform_disk", "radius": 20.0, "seed": 1}},
    "topology": {"kind": "ring", "pinned": {"evenly_spaced": 40}},
    "observers": {"target": {"alpha": 1.0, "beta": 1.0}, "leader": {"gamma": 1.0, "kappa": 1.0}},
    "controller": {"l": 100.0},
    "integration": {"scheme": "explicit", "dt": 1e-4, "t_final": 20.0, "record_interval": 100},
}


def paper(dt=1e-4, shift=None):
    """The paper scenario, explicit at ``dt``; with ``shift`` (m) every position moved by
    (shift, shift) and the observers started 10 m from the truth (seeded)."""
    cfg = copy.deepcopy(PAPER)
    cfg["integration"].update(EXPLICIT, dt=dt, record_interval=int(round(1e-2 / dt)))
    if shift is not None:
        for key in ("target", "leader"):
            cfg[key]["p0"] = [c + shift for c in cfg[key]["p0"]]
        cfg["followers"]["p0"] = [[c + shift for c in p] for p in cfg["followers"]["p0"]]
        cfg["observers"]["init"] = {"error": 10.0, "seed": 3}
    return cfg


def band(res, seconds=1.0):
    """Largest target- and leader-observer error over the last ``seconds`` of the run."""
    last = res.t >= res.t[-1] - seconds
    return float(res.target_obs_error[last].max()), float(res.leader_obs_error[last].max())


def row_of(res, ref):
    """The measured quantities of one run against the f64 run ``ref``."""
    bt, bl = band(res)
    biggest = float(max(np.max(np.abs(res.final_state)), np.max(np.abs(res.agents)),
                        np.max(np.abs(res.target))))
    return {
        "settling_time": res.summary["settling_time"],
        "band_target_obs": bt, "band_leader_obs": bl,
        "run_s": res.summary["wall_time"]["run_s"],
        "position_max_abs_diff_vs_f64": float(np.max(np.abs(res.agents[..., :2] - ref.agents[..., :2]))),
        "target_position_max_abs_diff_vs_f64": float(np.max(np.abs(res.target[..., :2] - ref.target[..., :2]))),
        "target_final_position": [float(v) for v in res.target[-1, :2]],
        "final_distance_error_max": res.summary["final"]["distance_error_max"],
        "state_max_abs": biggest,
        "float32_spacing_at_max": float(np.spacing(np.float32(biggest))),
        "substeps_total": res.summary.get("substeps", {}).get("total") if isinstance(res.summary.get("substeps"), dict) else None,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-ring", action="store_true", help="leave out the ring of 1,000 (slow)")
    args = ap.parse_args()
    cases = {"paper, dt 1e-4 (30 s)": paper(1e-4), "paper, dt 1e-5 (30 s)": paper(1e-5)}
    for shift in (0.0, 1e3, 1e4):
        cases[f"paper, observers 10 m off, shifted {shift:g} m, dt 1e-4"] = paper(1e-4, shift)
    if not args.no_ring:
        cases["ring M=1,000 (20 s)"] = RING
    out = {"machine": machine_info(), "load_1min_start": os.getloadavg()[0], "cases": {}}
    for name, cfg in cases.items():
        runs = {}
        for prec in ("f64", "f32"):
            t0 = time.perf_counter()
            runs[prec] = simulate(cfg, overrides=[f"integration.precision={prec}"])
            runs[prec].wall = time.perf_counter() - t0
        row = {prec: row_of(res, runs["f64"]) for prec, res in runs.items()}
        st64, st32 = row["f64"]["settling_time"], row["f32"]["settling_time"]
        row["settling_rel_diff"] = {k: (abs(st32[k] - st64[k]) / st64[k] if st64[k] and st32[k] else None)
                                    for k in st64}
        row["load_1min"] = os.getloadavg()[0]
        out["cases"][name] = row
        print(name, json.dumps(row, indent=1), flush=True)
    out["load_1min_end"] = os.getloadavg()[0]
    (HERE / "precision.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
