"""Is the steady error of sampled exchange the integrator's or the exchange's? The ring of 100
at T_s = 4 ms with dt = 0.5, 1 and 2 ms (32 members each, as run_study.py): the exchange's error
depends on T_s and not on dt; explicit Euler's band (docs/model.md) would scale with dt.

    PYTHONPATH=$PWD python experiments/sampled/dt_check.py --out experiments/sampled
"""

import argparse
import json
from pathlib import Path

from run_study import run_case, scenario  # noqa: F401 - same scenario and metrics

import run_study


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="experiments/sampled")
    a = ap.parse_args()
    rows = []
    base = run_study.scenario
    for dt in (0.5e-3, 1e-3, 2e-3):
        def scen(*args, _dt=dt, **kw):
            raw = base(*args, **kw)
            raw["integration"]["dt"] = _dt
            raw["integration"]["record_interval"] = max(1, round(0.05 / _dt))
            return raw
        run_study.scenario = scen
        row = run_case(dict(m=100, graph="ring", scheme="sampled", period_ms=4, trigger=False),
                       20.0, run_study.MEMBERS)
        row["dt"] = dt
        rows.append(row)
        print(f"dt = {dt * 1e3:g} ms: steady target error median {row['steady_target_error']['q50']:.4g} m "
              f"(bound {row['bound_target']:.4g}), wall {row['wall_s']:.0f} s", flush=True)
    run_study.scenario = base
    Path(a.out, "dt_check.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
