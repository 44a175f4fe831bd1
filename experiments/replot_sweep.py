"""Redraw a recorded sweep's figures from its rows, without rerunning a case.

    PYTHONPATH=$PWD python experiments/replot_sweep.py experiments/scaling/results [DIR ...]

reads each folder's ``results.json`` (the rows) and ``sweep.json`` (the swept keys) as written by
``ti-encircle sweep`` and writes the figures ``ti-encircle sweep`` would have drawn with this
code (``sweep_settling.png``, with ``followers.count`` swept also ``sweep_lambda_min.png``,
``sweep_distance_error.png`` and ``sweep_wall_time.png``) into the same folder.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ti_encircle.plots.run import save_figures
from ti_encircle.plots.sweep import sweep_figures


def replot(folder: Path) -> list[Path]:
    rows = json.loads((folder / "results.json").read_text())["rows"]
    cases = json.loads((folder / "sweep.json").read_text())["cases"]
    swept = list(cases[0]["values"])
    return save_figures(sweep_figures(rows, swept), folder)


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    for d in argv:
        for p in replot(Path(d)):
            print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
