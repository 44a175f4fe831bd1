"""The time estimate against the measured wall time of ``ti-encircle run``, config by config.

For every scenario in ``configs/*.yaml`` (experiment files are skipped) and every extra case of
``--extras`` (the shipped configs with overrides, see EXTRAS), this script

1. estimates the run as ``ti-encircle validate`` does (``ti_encircle.problem.estimate.estimate_time`` with
   the start-up and the files counted; the calibration in force, the compile state of this
   machine's offline cache at that moment);
2. runs ``python -m ti_encircle.cli run CONFIG --quiet --out TMP`` in a fresh process and times it
   (start-up, compile, run and files: what a user waits for);
3. writes, per case, the estimate's parts, the measured wall time, the engine's own compile and
   run seconds (summary.json) and the ratio estimate / measured, to ``--out`` (JSON and Markdown).

Generic over configs/: rerun it after adding configs. Usage (from the repository root)::

    python experiments/estimate/measure.py [--extras] [--only NAME ...] [--out experiments/estimate]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: Quick cases beyond the shipped configs: (name, config, overrides).
EXTRAS = [
    ("paper explicit dt=1e-4", "configs/paper.yaml",
     ["integration.scheme=explicit", "integration.dt=1e-4"]),
    ("paper + avoidance", "configs/paper.yaml",
     ["vehicle={radius: 0.1}", "safety={radius: 0.5, gain: 2.0}"]),
    ("paper explicit + noise, loss, 10 s", "configs/paper.yaml",
     ["integration.scheme=explicit", "integration.dt=1e-4", "integration.t_final=10",
      "communication={noise: {std: 0.01, seed: 1}, loss: {model: bernoulli, p: 0.1, seed: 1}}"]),
    ("paper explicit, rotating ring, 10 s", "configs/paper.yaml",
     ["integration.scheme=explicit", "integration.dt=1e-4", "integration.t_final=10",
      "controller.omega=0.2"]),
    ("paper ensemble of 64, explicit 5 s", "configs/paper.yaml",
     ["integration.scheme=explicit", "integration.dt=1e-4", "integration.t_final=5",
      "integration.record_interval=100",
      "ensemble={size: 64, seed: 1, perturb: {observer_error: [0.01, 1.0]}}"]),
    ("rgg_200 explicit dt=1e-4, 3 s", "configs/rgg_200.yaml",
     ["integration.scheme=explicit", "integration.dt=1e-4", "integration.t_final=3"]),
]


def is_scenario(path: Path) -> bool:
    from ti_encircle.config import read_yaml

    raw = read_yaml(path)
    return isinstance(raw, dict) and not ("base" in raw and ("axes" in raw or "cases" in raw))


def estimate(config: str, overrides: list[str]) -> dict:
    from ti_encircle.config import load_config
    from ti_encircle.problem.estimate import estimate_time
    from ti_encircle.problem.scheme_choice import choose_scheme
    from ti_encircle.topology import build_topology

    cfg = load_config(ROOT / config, overrides)
    topo = build_topology(cfg)
    est = estimate_time(cfg, topo, choose_scheme(cfg, topo).scheme, startup=True, output=True,
                        compiled=[])
    return est.to_dict()


def measure(config: str, overrides: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "ti_encircle.cli", "run", str(ROOT / config), "--quiet",
               "--out", tmp, "--max-hours", "100"]
        for o in overrides:
            cmd += ["--set", o]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            return {"wall_s": wall, "error": proc.stderr.strip()[-500:]}
        summary = json.loads((Path(tmp) / "summary.json").read_text())
    wt = summary.get("wall_time", {})
    return {"wall_s": wall, "engine_compile_s": wt.get("compile_s"), "engine_run_s": wt.get("run_s"),
            "n_steps": summary.get("n_steps")}


def table(rows: list[dict]) -> str:
    head = ("| case | steps | scheme, launch | compile (est.) | estimated s | measured s | "
            "ratio est./meas. | engine run: est. / meas. s | load |")
    lines = [head, "|---|---:|---|---|---:|---:|---:|---:|---:|"]
    for r in rows:
        e, m = r["estimate"], r["measured"]
        if "error" in m:
            lines.append(f"| {r['name']} | {e['n_steps']:,} | | | {e['total_s']:.1f} | failed | | | |")
            continue
        comp = "/".join(sorted(set(e["compile"].values()))) or "-"
        run_m = m.get("engine_run_s")
        lines.append(
            f"| {r['name']} | {e['n_steps']:,} | {e['scheme']}, {e['launch']} | "
            f"{comp} {e['parts_s']['compile']:.1f} s | {e['total_s']:.1f} | {m['wall_s']:.1f} | "
            f"{e['total_s'] / m['wall_s']:.2f} | {e['parts_s']['run']:.2f} / "
            f"{run_m if run_m is None else f'{run_m:.2f}'} | {r.get('load_before', float('nan')):.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--extras", action="store_true", help="also the quick cases of EXTRAS")
    ap.add_argument("--only", nargs="*", help="only the cases whose name contains one of these")
    ap.add_argument("--out", default=str(ROOT / "experiments" / "estimate"))
    ap.add_argument("--stem", default="measured")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    cases = [(p.stem, str(p.relative_to(ROOT)), []) for p in sorted((ROOT / "configs").glob("*.yaml"))
             if is_scenario(p)]
    if args.extras:
        cases += EXTRAS
    if args.only:
        cases = [c for c in cases if any(o in c[0] for o in args.only)]
    rows = []
    for name, config, over in cases:
        est = estimate(config, over)
        got = measure(config, over)
        row = {"name": name, "config": config, "overrides": over, "estimate": est, "measured": got,
               "load_before": os.getloadavg()[0]}
        if "error" not in got:
            row["ratio"] = est["total_s"] / got["wall_s"]
            print(f"{name}: estimated {est['total_s']:.1f} s, measured {got['wall_s']:.1f} s, "
                  f"ratio {row['ratio']:.2f} (load {row['load_before']:.1f})", flush=True)
        else:
            print(f"{name}: run failed: {got['error']}", flush=True)
        rows.append(row)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from ti_encircle.problem.calibration import load_calibration

    doc = {"calibration": load_calibration().source, "rows": rows}
    (out / f"{args.stem}.json").write_text(json.dumps(doc, indent=1) + "\n")
    (out / f"{args.stem}.md").write_text(table(rows))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
