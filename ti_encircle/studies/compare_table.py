"""The table of ``ti-encircle compare``: one row per topology, each metric's median/min/max over the
seeds (:func:`aggregate`), and the aligned text it prints (:func:`format_table`).

The metrics carry the names of every study (:mod:`ti_encircle.studies.rows`); a settling time
of None is "never" (sorted last, printed ``never``).
"""

from __future__ import annotations

import math

from .rows import NEVER_METRICS
from .tabulate import NO_STATS, fmt_time, stats

__all__ = ["METRICS", "aggregate", "format_table"]

#: The metrics of a table row, in column order: (key, table header, format).
METRICS = (
    ("topology.n_edges", "edges", "d"),
    ("topology.max_degree", "max deg", "d"),
    ("topology.diameter", "diam", "d"),
    ("lambda_min_H", "lmin(H)", ".4g"),
    ("lambda_max_H", "lmax(H)", ".4g"),
    ("T1_max", "T1max", ".4g"),
    ("T2_max", "T2max", ".4g"),
    ("settling_time.target_observer", "settle(9)", ".4g"),
    ("settling_time.leader_observer", "settle(16)", ".4g"),
    ("settling_time.formation", "settle(f)", ".4g"),
    ("final.distance_error_max", "dist err", ".3g"),
    ("final.slot_angle_error_max_deg", "slot err", ".3g"),
    ("min_inter_agent_distance", "min dist", ".3g"),
    ("peak_abs_u", "peak |u|", ".4g"),
    ("wall_time.run_s", "run s", ".3g"),
)


def aggregate(runs) -> list[dict]:
    """The per-topology table: each metric's median/min/max over the seeds, sorted by the leader
    observer's settling time (never last), then the target observer's, then λmin(H), largest first."""
    by_label: dict[str, list[CompareRun]] = {}
    for r in runs:
        by_label.setdefault(r.spec.label, []).append(r)
    table = []
    for label, group in by_label.items():
        row = {"topology": label, "kind": group[0].spec.kind, "n_seeds": len(group),
               "params": group[0].row["params"] if len(group) == 1 else
               {k: v for k, v in group[0].row["params"].items() if k != "seed"}}
        for key, _, _ in METRICS:
            vals = [r.row[key] for r in group]
            row[key] = stats(vals) if not any(v is None and key not in NEVER_METRICS for v in vals) \
                else dict(NO_STATS)
        row["n_settled_leader_observer"] = sum(r.row["settling_time.leader_observer"] is not None for r in group)
        row["n_settled_target_observer"] = sum(r.row["settling_time.target_observer"] is not None for r in group)
        # issue 28: whether each bound's hypotheses held on every seed (ti_encircle.problem.bound_checks)
        row["bounds_apply"] = {k: all(r.row.get(f"bounds.{k}.applies", True) is not False for r in group)
                               for k in ("T1_max", "T2_max")}
        table.append(row)

    def inf(v):
        return math.inf if v is None else v

    table.sort(key=lambda r: (inf(r["settling_time.leader_observer"]["median"]),
                              inf(r["settling_time.target_observer"]["median"]),
                              -(r["lambda_min_H"]["median"] or 0.0), r["topology"]))
    for rank, row in enumerate(table, 1):
        row["rank"] = rank
    return table


def _cell(v, fmt: str) -> str:
    if fmt == "d" and v is not None:
        return f"{v:.4g}" if isinstance(v, float) else str(v)
    return fmt_time(v, fmt, unit="")


def _cell_stats(st: dict, fmt: str, n_seeds: int, key: str) -> str:
    if st["median"] is None and st["min"] is None and key not in NEVER_METRICS:
        return "-"
    med = _cell(st["median"], fmt)
    if n_seeds == 1 or st["min"] == st["max"]:
        return med
    return f"{med} [{_cell(st['min'], fmt)}-{_cell(st['max'], fmt)}]"


def format_table(result) -> str:
    """The aligned text table ``ti-encircle compare`` prints, with a legend below it."""
    setup = result.setup
    headers = ["#", "topology"] + [h for _, h, _ in METRICS]
    body = []
    for row in result.table:
        cells = [str(row["rank"]), row["topology"]]
        for key, _, fmt in METRICS:
            cell = _cell_stats(row[key], fmt, row["n_seeds"], key)
            if not row.get("bounds_apply", {}).get(key, True):
                cell += "*"  # the bound's hypotheses fail (issue 28)
            cells.append(cell)
        body.append(cells)
    widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(headers)]

    def line(cells):
        return "  ".join(c.ljust(w) if i == 1 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    k = setup["n_seeds"]
    title = (f"{setup['n_followers']} followers + leader, pinned {setup['pinned']}, "
             f"{setup['scheme']} scheme on {setup['backend']}, dt = {setup['dt']:g} s, "
             f"t_final = {setup['t_final']:g} s" + (f", {k} seeds: median [min-max]" if k > 1 else ""))
    out = [title, line(headers), "  ".join("-" * w for w in widths)]
    out += [line(c) for c in body]
    out.append(f"sorted by settle(16), then settle(9), then lmin(H). settle(9)/settle(16): first time "
               f"after which the target/leader observer error stays < {setup['settle_tol']:g}; "
               "settle(f): the formation's (distance and slot errors within metrics.formation_*_tol); "
               "never: not below it for metrics.min_dwell before t_final; T1max (11), T2max (17) as printed (N = all agents), "
               "* where the bound does not apply (its hypotheses fail: bounds.<name>.reason in the rows); "
               "dist err (m), slot err (deg): final; min dist (m): closest approach of two agents; "
               "times in s.")
    return "\n".join(out)
