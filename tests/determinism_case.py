"""Child-process script of tests/test_determinism.py: run cases, print one digest per case.

``python determinism_case.py M1 M2 ...`` runs, in this one process and in this order, the
determinism case of every count (a ring pinned at 300 followers, more followers than the dense eigen-solve
takes, so lambda_min(H) comes from ARPACK), and prints one JSON line per case: its count, the
SHA-256 of its summary (less wall times and versions) and of each of its arrays.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from helpers import PAPER  # noqa: E402

from ti_encircle import simulate  # noqa: E402
from ti_encircle.core.gains import sor_omega  # noqa: E402

#: The case: a ring pinned at 300 evenly spaced followers, 2,050 and more, a few explicit steps on the reference.
OVERRIDES = {
    "followers.p0": None, "followers.init": {"distribution": "uniform_box", "seed": 0},
    "observers.target.alpha": 1.0, "observers.target.beta": 1.0,
    "observers.leader.gamma": 1.0, "observers.leader.kappa": 20.0,
    "integration.backend": "numpy", "integration.scheme": "explicit",
    "topology.pinned": {"evenly_spaced": 300},  # lambda_min(H) inside a cluster: ARPACK's slow case
    "integration.dt": 1e-3, "integration.t_final": 0.004, "integration.record_interval": 2,
}


def digest(res) -> dict:
    """SHA-256 of a run's summary (without wall times and versions) and of each array."""
    summ = {k: v for k, v in res.summary.items() if k not in ("wall_time", "versions")}
    out = {"summary": hashlib.sha256(json.dumps(summ, sort_keys=True).encode()).hexdigest(),
           "lambda_min_H": repr(res.summary["lambda_min_H"]),
           "lambda_max_H": repr(res.summary["lambda_max_H"]),
           # the implicit scheme's over-relaxation factor (integration.implicit_omega: auto)
           "implicit_omega": repr(sor_omega(res.topology))}
    for name, arr in res.arrays().items():
        out[name] = hashlib.sha256(arr.tobytes()).hexdigest()
    return out


def run_case(count: int, backend: str = "numpy"):
    return simulate(PAPER, overrides={**OVERRIDES, "followers.count": count,
                                      "integration.backend": backend})


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        m = int(arg)
        print(json.dumps({"count": m, **digest(run_case(m))}), flush=True)
