"""One flattened metric row per run, the same names in every study.

A run's ``summary.json`` becomes dotted names (``settling_time.leader_observer``,
``final.distance_error_max``, ``topology.n_edges``, ``wall_time.run_s``, ``lambda_min_H``, ...):
``ti-encircle sweep`` keeps them all, ``ti-encircle compare`` the ones of :data:`COMPARE_METRICS`,
under the same names, in its CSV, JSON and table.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["NOT_METRICS", "flatten", "flatten_summary", "metric_row", "NEVER_METRICS"]

#: summary.json entries that are not metrics (kept out of the rows).
NOT_METRICS = ("config", "versions", "bounds_note")
#: Settling times: None means never settled (not a missing value).
NEVER_METRICS = ("settling_time.target_observer", "settling_time.leader_observer",
                 "settling_time.formation")


def flatten(d: Mapping, prefix: str = "") -> dict[str, Any]:
    """Nested mappings as one level of dotted names (lists stay values)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, name + "."))
        else:
            out[name] = v
    return out


def flatten_summary(summary: Mapping) -> dict[str, Any]:
    """The metrics of ``summary.json`` as dotted names (without the config and versions), with
    ``topology.n_pinned`` (the number of pinned followers) beside ``topology.pinned``."""
    flat = flatten({k: v for k, v in summary.items() if k not in NOT_METRICS})
    if "topology.pinned" in flat:
        flat["topology.n_pinned"] = len(flat["topology.pinned"])
    return flat


def metric_row(summary: Mapping, names, defaults: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The metrics ``names`` of a summary, flattened (a name it lacks: ``defaults`` or None)."""
    flat = flatten_summary(summary)
    defaults = defaults or {}
    return {n: flat.get(n, defaults.get(n)) for n in names}
