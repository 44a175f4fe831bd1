"""Fit and check the band estimate of ti_encircle.problem.scheme_choice against bands.json.

Run from the repository root: python experiments/band_calibration/fit.py experiments/band_calibration/bands.json
"""
import json, math, numpy as np, sys
rows = json.load(open(sys.argv[1]))
sys.path.insert(0, '.')
from ti_encircle.config import load_config
from ti_encircle.topology import build_topology
from ti_encircle.problem.scheme_choice import chattering_band
out=[]
for r in rows:
    ov = {"followers.count": r["m"], "followers.p0": None,
          "followers.init": {"distribution": "uniform_box", "box": [[-5, 5], [-5, 5]], "seed": 0},
          "topology.kind": r["kind"], "topology.pinned": [1],
          "observers.target.alpha": (r["gains"] if r["gains"]=="paper" else float(r["gains"])),
          "observers.target.beta": (r["gains"] if r["gains"]=="paper" else float(r["gains"])),
          "observers.leader.gamma": (r["gains"] if r["gains"]=="paper" else float(r["gains"])),
          "observers.leader.kappa": (r["gains"] if r["gains"]=="paper" else float(r["gains"])),
          "integration.dt": r["dt"], "integration.t_final": 1.0, "integration.record_interval": 1}
    cfg = load_config("configs/paper.yaml", ov)
    est = chattering_band(cfg, build_topology(cfg))
    for w in ("target", "leader"):
        meas = r[f"band_{w}"]; e = est[f"{w}_observer"]
        out.append((r["kind"], r["m"], r["gains"], r["dt"], w, meas, e, meas/e))
for o in out: print("%-17s %4d %6s %6g %6s meas %.3g est %.3g ratio %.2f" % o)
rat = np.array([o[-1] for o in out]); meas=np.array([o[5] for o in out])
sel = meas < 0.1  # linear regime (band small against the sig^2 terms' scale)
print("all: ratio median %.2f min %.2f max %.2f" % (np.median(rat), rat.min(), rat.max()))
print("meas<0.1: n=%d ratio median %.2f min %.2f max %.2f" % (sel.sum(), np.median(rat[sel]), rat[sel].min(), rat[sel].max()))

# fit log(meas / (dt g_eff / lam)) = c + q log(rho_mean)
from ti_encircle.problem.scheme_choice import _effective_gain
from ti_encircle.core.gains import observer_gains
X=[];Y=[];lab=[]
for r in rows:
    for w, key in (("target","beta"),("leader","kappa")):
        meas=r[f"band_{w}"]
        if meas>=0.1: continue
        ov = {"followers.count": r["m"], "followers.p0": None, "followers.init": {"distribution": "uniform_box", "seed": 0},
              "topology.kind": r["kind"], "topology.pinned": [1],
              "observers.target.beta": (r["gains"] if r["gains"]=="paper" else float(r["gains"])),
              "observers.leader.kappa": (r["gains"] if r["gains"]=="paper" else float(r["gains"])),
              "integration.dt": r["dt"], "integration.t_final": 1.0, "integration.record_interval": 1}
        cfg = load_config("configs/paper.yaml", ov); topo=build_topology(cfg)
        g=_effective_gain(observer_gains(cfg)[key])
        rho=(4*topo.n_edges+topo.a0.sum())/r["m"]
        X.append([1, math.log(rho), math.log(topo.max_row_abs_sum)]); Y.append(math.log(meas/(r["dt"]*g/topo.lambda_min_h))); lab.append((r["kind"],r["m"]))
X=np.array(X);Y=np.array(Y)
for cols in ([0,1],[0,2],[0,1,2]):
    coef,res,_,_=np.linalg.lstsq(X[:,cols],Y,rcond=None)
    pred=X[:,cols]@coef
    print(cols, coef, "ratio range", np.exp((Y-pred).min()), np.exp((Y-pred).max()), "median", np.exp(np.median(Y-pred)))
