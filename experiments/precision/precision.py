"""integration.precision: f32 against f64 on the paper scenario and on a ring of 1,000 followers.

Run from the repository root: ``python experiments/precision/precision.py`` (writes
``experiments/precision/precision.json``). For each case and precision: the settling times, the
explicit chattering band (the largest observer error over the last second of the run), and the
largest difference of the recorded positions from the f64 run.
"""

import json
import os
import time
from pathlib import Path

import numpy as np

from ti_encircle import simulate
from ti_encircle.bench import machine_info

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
RING = {
    "target": {"p0": [0.0, 0.0], "v0": [0.5, 0.2]},
    "leader": {"p0": [-3.0, 2.0]},
    "followers": {"count": 1000, "init": {"distribution": "uniform_disk", "radius": 20.0, "seed": 1}},
    "topology": {"kind": "ring", "pinned": {"evenly_spaced": 40}},
    "observers": {"target": {"alpha": 1.0, "beta": 1.0}, "leader": {"gamma": 1.0, "kappa": 1.0}},
    "controller": {"l": 100.0},
    "integration": {"dt": 1e-4, "t_final": 20.0, "record_interval": 100},
}
CASES = {"paper (30 s)": (ROOT / "configs" / "paper.yaml", []), "ring M=1,000 (20 s)": (RING, [])}


def band(res, seconds=1.0):
    """Largest target- and leader-observer error over the last ``seconds`` of the run."""
    last = res.t >= res.t[-1] - seconds
    return float(res.target_obs_error[last].max()), float(res.leader_obs_error[last].max())


def main():
    out = {"machine": machine_info(), "load_1min_start": os.getloadavg()[0], "cases": {}}
    for name, (cfg, over) in CASES.items():
        runs = {}
        for prec in ("f64", "f32"):
            t0 = time.perf_counter()
            runs[prec] = simulate(cfg, overrides=over + [f"integration.precision={prec}"])
            runs[prec].wall = time.perf_counter() - t0
        row = {}
        for prec, res in runs.items():
            bt, bl = band(res)
            row[prec] = {"settling_time": res.summary["settling_time"], "band_target_obs": bt,
                         "band_leader_obs": bl, "run_s": res.summary["wall_time"]["run_s"],
                         "position_max_abs_diff_vs_f64": float(np.max(np.abs(
                             res.agents[..., :2] - runs["f64"].agents[..., :2]))),
                         "final_distance_error_max": res.summary["final"]["distance_error_max"]}
        st64, st32 = row["f64"]["settling_time"], row["f32"]["settling_time"]
        row["settling_rel_diff"] = {k: (abs(st32[k] - st64[k]) / st64[k] if st64[k] and st32[k] else None)
                                    for k in st64}
        out["cases"][name] = row
        print(name, json.dumps(row, indent=1))
    out["load_1min_end"] = os.getloadavg()[0]
    (HERE / "precision.json").write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
