"""Observer and formation errors against the target's maneuver and the ring's rotation.

Three series on the paper scenario (configs/paper.yaml: beta_a,min = 1, kappa_a,min = 0.5,
sigma = 1, r = 5.6956), explicit Euler at dt = 1e-4 on the Taichi engine:

* sinusoid: ``u_T = A sin(t)`` on both axes, A chosen for target-observer margins
  beta_a,min / (r A) from 4 down to 0.35 (40 s);
* circle: a pure circle at V = 1 m/s (the target starts on it), R chosen for the same margins (40 s);
* rotation: controller.omega from 0 to 0.3 rad/s, no target input (40 s).

For each: the three margins of docs/maneuver.md (section 2: target observer (9), leader
observer (16), controller (21)), the settling times, the largest target/leader observer errors
over the last half of the run, and the formation's errors at t_final (against the turning slots).

Run from the repository root: ``python experiments/maneuver/study.py`` (writes study.json and
study.md beside this file). ``--full`` runs twice the horizons and more points.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from ti_encircle.config import scenarios
from ti_encircle import simulate
from ti_encircle.features.target_input.config import input_encoding
from ti_encircle.features.target_input.margins import (controller_margin, leader_observer_margin,
                                                       target_observer_margin)
from ti_encircle.features.target_input.model import circle_initial_state, input_sup
from ti_encircle.core.gains import observer_gains

HERE = Path(__file__).resolve().parent
R = 5.6956
FULL = "--full" in sys.argv


def run(cfg: dict) -> dict:
    res = simulate(cfg)
    c = res.config
    g = observer_gains(c)
    u_sup = input_sup(input_encoding(c), c.integration.t_final)
    n = c.followers.count + 1
    late = res.t >= res.t[-1] / 2
    fin = res.summary["final"]
    return {
        "margin_target_observer": float(target_observer_margin(g["beta"], R, u_sup)),
        "margin_leader_observer": float(leader_observer_margin(g["kappa"], R, u_sup, c.controller.l,
                                                               c.controller.omega)),
        "margin_controller": float(controller_margin(np.full(n, c.controller.sigma), R, u_sup)),
        "settling_time": res.settling_time,
        "target_obs_error_late_max": float(res.target_obs_error[late].max()),
        "leader_obs_error_late_max": float(res.leader_obs_error[late].max()),
        "distance_error_final": fin["distance_error_max"],
        "slot_angle_error_final_deg": fin["slot_angle_error_max_deg"],
    }


def base(t_final: float) -> dict:
    cfg = scenarios.paper()
    cfg["integration"].update(scheme="explicit", dt=1e-4, t_final=t_final * (2 if FULL else 1),
                              record_interval=100)
    return cfg


def main() -> None:
    t0 = time.time()
    margins = [4.0, 2.0, 1.2, 0.9, 0.6, 0.35] + ([1.5, 1.05, 0.95, 0.8] if FULL else [])
    out = {"sinusoid": [], "circle": [], "rotation": []}
    for m in sorted(margins, reverse=True):
        amp = 1.0 / (R * m)  # beta_a,min = 1
        cfg = base(40.0)
        cfg["target"]["input"] = {"sinusoid": {"amplitude": [amp, amp], "omega": 1.0}}
        out["sinusoid"].append({"amplitude": amp, **run(cfg)})
        # circle at V = 1: |u| = (V^2 / R) sqrt(1 + (V / (r R))^2) = 1 / (r m)
        rad = 1.0
        for _ in range(50):  # fixed point for R
            rad = R * m * np.sqrt(1.0 + (1.0 / (R * rad)) ** 2)
        cfg = base(40.0)
        p0 = cfg["target"]["p0"]
        v0, a0 = circle_initial_state(p0, [1.0, 0.0], 1.0, rad)
        cfg["target"].update(v0=v0.tolist(), a0=a0.tolist(),
                             input={"circle": {"speed": 1.0, "radius": float(rad)}})
        out["circle"].append({"radius": float(rad), **run(cfg)})
    omegas = [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3] + ([0.4, 0.5] if FULL else [])
    for w in omegas:
        cfg = base(40.0)
        cfg["controller"]["omega"] = w
        out["rotation"].append({"omega": w, **run(cfg)})
    out["wall_s"] = time.time() - t0
    (HERE / "study.json").write_text(json.dumps(out, indent=1))
    (HERE / "study.md").write_text(table(out))
    print(table(out))


def _f(x, fmt="{:.3g}"):
    return "never" if x is None else fmt.format(x)


def table(out: dict) -> str:
    lines = [f"Recorded by `python experiments/maneuver/study.py` ({out['wall_s']:.0f} s wall).", ""]
    for name, key, unit in (("sinusoid", "amplitude", "A (m/s²)"), ("circle", "radius", "R (m)"),
                            ("rotation", "omega", "ω (rad/s)")):
        lines += [f"### {name}", "",
                  f"| {unit} | margin (9) | margin (16) | margin (21) | settled (9) s | settled (16) s "
                  "| formation s | max err (9), 2nd half | max err (16), 2nd half | distance err, end (m) "
                  "| slot err, end (deg) |",
                  "|" + "---|" * 11]
        for row in out[name]:
            st = row["settling_time"]
            lines.append(
                f"| {row[key]:.4g} | {_f(row['margin_target_observer'])} | "
                f"{_f(row['margin_leader_observer'])} | {_f(row['margin_controller'])} | "
                f"{_f(st['target_observer'])} | {_f(st['leader_observer'])} | {_f(st['formation'])} | "
                f"{row['target_obs_error_late_max']:.2g} | {row['leader_obs_error_late_max']:.2g} | "
                f"{row['distance_error_final']:.2g} | {row['slot_angle_error_final_deg']:.2g} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
