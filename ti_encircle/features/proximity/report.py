"""The ``collisions`` entry of ``summary.json`` and its line in the printed summary (issue #11).

Built from a run's ``collision_*`` statistics (:class:`~ti_encircle.backends.contract.CollisionStats`,
measured at every outer step's state t_k = k dt, k = 0..n_steps, by both backends) and the
scenario's ``vehicle`` and ``safety`` sections (docs/collisions.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

__all__ = ["collision_summary", "collision_line", "member_collisions", "ensemble_collisions",
           "COLLISION_METRICS"]

#: The ``collisions.*`` names that studies (compare rows, ensemble aggregates) report.
COLLISION_METRICS = ("collisions.min_distance", "collisions.steps", "collisions.time_in_collision",
                     "collisions.max_pairs", "collisions.first_time")


def collision_summary(stats: Mapping, cfg, dt: float) -> dict | None:
    """``summary.json``'s ``collisions``, or None where the run measured no proximity.

    Parameters
    ----------
    stats : mapping
        One member's statistics (Python scalars), with the ``collision_*`` names.
    cfg : ScenarioConfig
    dt : float
        The outer step, s.

    Returns
    -------
    dict or None
        ``min_distance`` (m; None where no pair ever came within ``search_radius``: then every
        distance at every step was larger), ``pair`` ([i, j], j = N the target, or None),
        ``time`` (s, of the minimum), ``steps`` (steps with a pair closer than
        ``collision_distance`` = 2 vehicle.radius), ``time_in_collision`` (``steps`` x dt, s),
        ``max_pairs``, ``first_time`` (s, None if none), ``search_radius``,
        ``collision_distance`` (m), ``avoidance`` (bool), ``sampled_every_step`` (true).
    """
    if "collision_min_distance" not in stats:
        return None
    from .config import proximity_spec

    spec = proximity_spec(cfg)
    d = float(stats["collision_min_distance"])
    found = math.isfinite(d)
    first = int(stats["collision_first_step"])
    return {
        "min_distance": d if found else None,
        "pair": [int(stats["collision_pair_i"]), int(stats["collision_pair_j"])] if found else None,
        "time": float(int(stats["collision_min_step"]) * dt) if found else None,
        "steps": int(stats["collision_steps"]),
        "time_in_collision": float(int(stats["collision_steps"]) * dt),
        "max_pairs": int(stats["collision_max_pairs"]),
        "first_time": float(first * dt) if first >= 0 else None,
        "search_radius": float(spec.search_radius),
        "collision_distance": float(spec.collision_distance),
        "avoidance": bool(spec.avoid),
        "sampled_every_step": True,
        **_filter_block(stats),
    }


def _filter_block(stats: Mapping) -> dict:
    """``filter`` of ``collisions`` with the safety filter (``safety.method: cbf``): its
    ``infeasible_steps`` (evaluations, one per (sub-)step, whose programme had to be relaxed)
    and ``max_relaxation`` (m/s^2); empty without it."""
    if "cbf_infeasible_steps" not in stats:
        return {}
    return {"filter": {"method": "cbf", "infeasible_steps": int(stats["cbf_infeasible_steps"]),
                       "max_relaxation": float(stats["cbf_max_relaxation"])}}


def collision_line(summary: Mapping) -> str | None:
    """The printed summary's line for ``summary["collisions"]`` (None where absent)."""
    c = summary.get("collisions")
    if not c:
        return None
    n = summary.get("n_agents")
    if c["min_distance"] is None:
        closest = f"no pair within {c['search_radius']:g} m at any step"
    else:
        i, j = c["pair"]
        who = f"agent {i} and the target" if j == n else f"agents {i} and {j}"
        closest = f"closest {c['min_distance']:.3g} m ({who} at t = {c['time']:.4g} s)"
    if c["steps"]:
        coll = (f"COLLISIONS (< {c['collision_distance']:g} m) at {c['steps']} steps "
                f"({c['time_in_collision']:.4g} s), first at t = {c['first_time']:.4g} s, up to "
                f"{c['max_pairs']} pairs at once")
    else:
        coll = f"no collision (< {c['collision_distance']:g} m) at any step"
    f = c.get("filter")
    filt = (f"; safety filter infeasible at {f['infeasible_steps']} steps (largest relaxation "
            f"{f['max_relaxation']:.3g} m/s^2)") if f else ""
    return (f"  collisions{' (avoidance on)' if c['avoidance'] else ''}: {coll}; {closest}{filt}")


def member_collisions(stats: Mapping, cfg, dt: float, member: int) -> dict | None:
    """Member ``member``'s ``collisions`` (:func:`collision_summary`) of an ensemble's (B,)
    statistics; None where proximity was not measured."""
    if "collision_min_distance" not in stats:
        return None
    return collision_summary({k: v[member] for k, v in stats.items()
                              if k.startswith(("collision_", "cbf_"))}, cfg, dt)


def ensemble_collisions(stats: Mapping, cfg, dt: float) -> tuple[list, dict] | None:
    """Per-member ``collisions`` (:func:`collision_summary`) and their aggregate for an ensemble.

    Parameters
    ----------
    stats : mapping
        The ensemble's statistics, (B,) arrays.

    Returns
    -------
    (list of dict, dict) or None
        The members' entries, and ``min_distance`` (m, the smallest over members; None where no
        member had a pair within the search radius), ``worst_member``, ``members_with_collision``
        (count), ``fraction_with_collision``, ``steps_max``, ``steps_mean``, ``max_pairs``,
        ``first_time_min`` (s). None where proximity was not measured.
    """
    if "collision_min_distance" not in stats:
        return None
    size = len(stats["collision_min_distance"])
    members = [member_collisions(stats, cfg, dt, b) for b in range(size)]
    d = [m["min_distance"] for m in members]
    found = [v for v in d if v is not None]
    steps = [m["steps"] for m in members]
    firsts = [m["first_time"] for m in members if m["first_time"] is not None]
    hit = sum(1 for s in steps if s > 0)
    agg = {
        "min_distance": min(found) if found else None,
        "worst_member": int(d.index(min(found))) if found else None,
        "members_with_collision": hit,
        "fraction_with_collision": hit / size if size else 0.0,
        "steps_max": int(max(steps)) if steps else 0,
        "steps_mean": float(sum(steps) / size) if size else 0.0,
        "max_pairs": int(max(m["max_pairs"] for m in members)) if members else 0,
        "first_time_min": min(firsts) if firsts else None,
        "search_radius": members[0]["search_radius"] if members else None,
        "collision_distance": members[0]["collision_distance"] if members else None,
        "avoidance": members[0]["avoidance"] if members else False,
    }
    if members and "filter" in members[0]:  # the safety filter: its infeasible steps
        inf = [m["filter"]["infeasible_steps"] for m in members]
        agg["filter"] = {"method": "cbf", "infeasible_steps_max": int(max(inf)),
                         "infeasible_steps_mean": float(sum(inf) / size),
                         "max_relaxation": max(m["filter"]["max_relaxation"] for m in members)}
    return members, agg
