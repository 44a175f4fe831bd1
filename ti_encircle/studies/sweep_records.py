"""The records a sweep writes: one row per case (:func:`case_row`), the manifest
(:func:`manifest_record`), ``results.md`` (:func:`markdown_table`) and the per-case progress line
(:func:`progress_line`). A metric recorded as ``null`` (not finite when written, e.g. λmin(H) of a
run whose every follower dropped out) shows as ``n/a``."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

from ..results.files import NonFiniteWarning, finite_json
from ..core.messages import one_line
from .rows import flatten_summary
from .tabulate import compact, fmt_time

__all__ = ["case_row", "manifest_record", "markdown_table", "progress_line", "metric_cell",
           "bound_cell"]


def case_row(case, swept: Sequence[str], summary: Mapping | None, total_s: float,
             error: str | None = None) -> dict:
    """One row of ``results.json`` for a case: index, key, status, swept values, seed, the
    flattened summary, the total wall time and the error; a non-finite number as ``null``, with
    a warning naming the case (a case whose every follower dropped out has no λmin(H))."""
    row: dict[str, Any] = {"case_index": case.index, "case_key": case.key,
                           "status": "ok" if error is None else "failed"}
    row.update({k: case.values.get(k) for k in swept})  # None: a case of the list leaves it be
    row["seed"] = case.seed
    if summary is not None:
        for k, v in flatten_summary(summary).items():
            row[f"summary.{k}" if k in row else k] = v
    row["wall_time.total_s"] = total_s
    row["error"] = error
    clean, found = finite_json(row)  # strict JSON: a NaN metric (all followers dropped) as null
    if found:
        warnings.warn(f"{case.label}: {', '.join(found[:5])} not a finite number (NaN or "
                      "infinity); recorded as null", NonFiniteWarning, stacklevel=2)
    return clean


def manifest_record(exp, exp_path, cases, key: str) -> dict:
    """``sweep.json``: the experiment, its key and its cases (values, seed, key), the versions."""
    from ..results.fields import package_versions

    return {
        "experiment_key": key,
        "experiment_file": str(exp_path),
        "experiment": exp.model_dump(mode="json", exclude_none=True),
        "n_cases": len(cases),
        "cases": [{"case_index": c.index, "case_key": c.key, "values": c.values, "seed": c.seed}
                  for c in cases],
        "versions": package_versions(),
    }


def metric_cell(v, spec: str = ".3g") -> str:
    """A metric of a row: ``None`` (not finite when written) as ``n/a``."""
    return "n/a" if v is None else format(v, spec)


def progress_line(row: Mapping) -> str:
    if row["status"] != "ok":
        return f"FAILED: {one_line(row['error'])}"
    return (f"lambda_min(H) = {metric_cell(row['lambda_min_H'], '.4g')}, settled (9) "
            f"{fmt_time(row['settling_time.target_observer'])}, (16) "
            f"{fmt_time(row['settling_time.leader_observer'])}, final distance error "
            f"{metric_cell(row['final.distance_error_max'])} m, run {row['wall_time.total_s']:.2f} s")


def bound_cell(row: Mapping, key: str) -> str:
    """A bound's cell: its value, and "(does not apply)" where its hypotheses fail (issue 28)."""
    cell = metric_cell(row[key])
    return cell + " (does not apply)" if row.get(f"bounds.{key}.applies") is False else cell


def markdown_table(rows: Sequence[Mapping], swept: Sequence[str]) -> str:
    """``results.md``: one line per run, the swept values and the headline metrics.

    Columns: the swept keys, the seed (if any), lambda_min(H), T1max (11) and the target
    observer's settling time (9), T2max (17) and the leader observer's (16) (a bound whose
    hypotheses fail on the case marked "does not apply", ``bounds.<name>.reason`` in the row), the formation's
    (s; ``never``: not settled for ``metrics.min_dwell`` before t_final), the final distance error (m), the implicit solve's unconverged steps
    and the wall time (s).
    """
    seeded = any(r.get("seed") is not None for r in rows)
    head = [*swept, *(["seed"] if seeded else []), "λmin(H)", "T1max (11)", "settled (9)",
            "T2max (17)", "settled (16)", "formation settled", "final distance error",
            "unconverged steps", "wall s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [compact(r.get(k)) for k in swept] + ([str(r.get("seed"))] if seeded else [])
        if r.get("status") != "ok":
            cells += ["failed: " + one_line((str(r.get("error", "")).replace("|", "/").splitlines() or [""])[0])]
            cells += [""] * (len(head) - len(cells))
        else:
            unconv = r.get("implicit.unconverged_steps")
            cells += [metric_cell(r['lambda_min_H']), bound_cell(r, "T1_max"),
                      fmt_time(r["settling_time.target_observer"], unit=""), bound_cell(r, "T2_max"),
                      fmt_time(r["settling_time.leader_observer"], unit=""),
                      # rows recorded before settling_time.formation existed leave it blank
                      fmt_time(r["settling_time.formation"], unit="") if "settling_time.formation" in r else "",
                      metric_cell(r['final.distance_error_max']),
                      "" if unconv is None else str(unconv), f"{r['wall_time.total_s']:.1f}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
