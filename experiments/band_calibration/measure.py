"""Measure explicit Euler's chattering band over graphs, sizes, dt and gains (experiments/band_calibration).

Run from the repository root: python experiments/band_calibration/measure.py experiments/band_calibration/bands.json
"""
import json, sys, itertools, time
import numpy as np
import ti_encircle
from ti_encircle.config import load_config
from ti_encircle.topology import build_topology

rows = []
out = sys.argv[1]
cases = []
for kind, m in [("ring", 4), ("path", 4), ("ring", 16), ("path", 16), ("complete", 16), ("star", 16),
                ("random_geometric", 64), ("watts_strogatz", 64), ("ring", 64), ("complete", 64),
                ("ring", 32), ("grid", 64), ("path", 32)]:
    for gains in ("paper", 1.0, 4.0):
        for dt in (1e-3, 1e-4):
            cases.append((kind, m, gains, dt))
for kind, m, gains, dt in cases:
    t_final = 20.0 if dt >= 1e-3 else 15.0
    ov = {
        "followers.count": m, "followers.p0": None,
        "followers.init": {"distribution": "uniform_box", "box": [[-5, 5], [-5, 5]], "seed": 0},
        "topology.kind": kind, "topology.pinned": [1],
        "observers.target.alpha": gains, "observers.target.beta": gains,
        "observers.leader.gamma": gains, "observers.leader.kappa": gains,
        "observers.init": {"error": 1.0, "seed": 1},
        "integration.scheme": "explicit", "integration.dt": dt, "integration.t_final": t_final,
        "integration.record_interval": max(1, int(round(0.01 / dt))),
        "controller.l": 2.0 if m <= 8 else float(max(2.0, 0.1 * (m + 1))),
    }
    t0 = time.time()
    res = ti_encircle.simulate("configs/paper.yaml", overrides=ov)
    t = res.t
    tail = t >= 0.75 * t[-1]
    bt = float(np.max(res.target_obs_error[tail]))
    bl = float(np.max(res.leader_obs_error[tail]))
    topo = res.topology
    row = dict(kind=kind, m=m, gains=str(gains), dt=dt, band_target=bt, band_leader=bl,
               lam_min=float(topo.lambda_min_h), lam_max=float(topo.lambda_max_h),
               rho=float(topo.max_row_abs_sum), max_degree=int(topo.max_degree),
               st=res.settling_time, wall=time.time() - t0)
    rows.append(row)
    print(json.dumps(row), flush=True)
    json.dump(rows, open(out, "w"), indent=1)
