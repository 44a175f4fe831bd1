"""Check that two sweeps' rows are the same, wall times aside (e.g. in-process and --workers 2).

    python experiments/distributed/same_rows.py experiments/scaling/results out/distributed/scaling_w2

Prints how many rows each holds, how many of the first's cases the second has, and every
difference outside the ``wall_time.*`` columns (none expected); exits 1 if there is one.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def rows(d: str) -> dict:
    data = json.loads((Path(d) / "results.json").read_text(encoding="utf-8"))
    return {r["case_key"]: r for r in data["rows"]}


def main(a: str, b: str) -> int:
    ra, rb = rows(a), rows(b)
    common = [k for k in ra if k in rb]
    bad = 0
    for k in common:
        x = {c: v for c, v in ra[k].items() if not c.startswith("wall_time.")}
        y = {c: v for c, v in rb[k].items() if not c.startswith("wall_time.")}
        if x != y:
            bad += 1
            diff = sorted(c for c in set(x) | set(y) if x.get(c) != y.get(c))
            print(f"case {ra[k]['case_index']} ({k}): differs in {diff}")
    print(f"{a}: {len(ra)} rows; {b}: {len(rb)} rows; {len(common)} cases in both; "
          f"{len(common) - bad} identical outside wall_time.*, {bad} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
