"""Tables of many runs: CSV text, median/min/max, and the "never" formatter.

Settling times are None where a run never settled; :func:`stats` orders None as +inf (last) and
gives it back as None, :func:`fmt_time` prints it as ``never``, and the CSV writes it as an empty
cell.
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
from collections.abc import Mapping, Sequence

__all__ = ["columns", "cell", "csv_text", "stats", "fmt_time", "NO_STATS", "show", "compact"]

#: The statistics of a metric that is missing in some run.
NO_STATS = {"median": None, "min": None, "max": None}


def columns(rows: Sequence[Mapping]) -> list[str]:
    """Every key of the rows, in order of first appearance."""
    cols: dict[str, None] = {}
    for r in rows:
        cols.update(dict.fromkeys(r))
    return list(cols)


def cell(v) -> str:
    """A CSV cell: None empty, floats exact (``repr``), lists and mappings as compact JSON."""
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v, separators=(",", ":"))
    return str(v)


def csv_text(rows: Sequence[Mapping], cols: Sequence[str] | None = None) -> str:
    """CSV text: a header of ``cols`` (default: :func:`columns`) and one line per row."""
    cols = columns(rows) if cols is None else list(cols)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([cell(r.get(c)) for c in cols])
    return buf.getvalue()


def stats(values: list) -> dict:
    """``median``, ``min``, ``max`` of the values (None = never = +inf for the order, back to None
    in the output; any NaN: all None)."""
    xs = [math.inf if v is None else v for v in values]
    if any(isinstance(v, float) and math.isnan(v) for v in xs):
        return dict(NO_STATS)
    back = lambda v: None if v == math.inf else v  # noqa: E731
    med = statistics.median(xs)
    if all(isinstance(v, int) for v in xs) and med != int(med):
        med = float(med)
    return {"median": back(med), "min": back(min(xs)), "max": back(max(xs))}


def fmt_time(v, fmt: str = ".4g", unit: str = " s", never: str = "never") -> str:
    """A settling time for people: ``never`` (or the text given) for None, else ``v`` formatted."""
    return never if v is None else f"{format(v, fmt)}{unit}"


def show(v) -> str:
    """A value for a label: strings bare, others as compact JSON, cut to 40 characters."""
    s = json.dumps(v, separators=(",", ":")) if not isinstance(v, str) else v
    return s if len(s) <= 40 else s[:37] + "..."


def compact(v) -> str:
    """A swept value for a legend or table: mappings as their leaves (``kind`` bare), e.g.
    ``{kind: random_geometric, params: {seed: 1}}`` -> ``random_geometric seed=1``."""
    if isinstance(v, Mapping):
        parts = []
        for k, x in v.items():
            if isinstance(x, Mapping):
                parts.append(compact(x))
            else:
                parts.append(str(x) if k == "kind" else f"{k}={show(x)}")
        return " ".join(p for p in parts if p)
    return show(v)
