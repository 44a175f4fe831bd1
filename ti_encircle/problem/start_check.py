"""The feasibility of a scenario's start before it runs (``validate``; docs/collisions.md,
"Feasibility checks"): :func:`.features.proximity.feasibility.start_warnings` of the start the
configuration gives (the leader, the followers' ``p0`` or seeded layout, the target), with the
slots it assigns (``controller.slots``). A run checks its own start again (each ensemble member
its own, :meth:`ti_encircle.features.proximity.feature.Proximity.result_warnings`).
"""

from __future__ import annotations

import numpy as np

from ..features.proximity.config import proximity_spec
from ..features.proximity.feasibility import start_report, start_warnings
from .build import follower_positions
from .slots import slot_order

__all__ = ["start_positions", "validate_start_warnings", "validate_start_notes"]


def start_positions(cfg) -> tuple[np.ndarray, np.ndarray]:
    """The agents' positions at t = 0, (N, 2) m (row 0 the leader), and the target's, (2,) m."""
    pos = np.vstack([np.asarray(cfg.leader.p0, dtype=np.float64)[None, :2],
                     follower_positions(cfg)])
    return pos, np.asarray(cfg.target.p0, dtype=np.float64)[:2]


def _start(cfg):
    """(spec, report, where) of the configuration's start, or None without proximity."""
    spec = proximity_spec(cfg)
    if spec is None:
        return None
    pos, target = start_positions(cfg)
    slots = getattr(cfg.controller, "slots", None)
    slot_of = (slot_order(pos, target, float(cfg.controller.theta0))
               if slots is not None and slots.assign == "bearing" else None)
    ens = getattr(cfg, "ensemble", None)
    perturbed = ens is not None and (bool(getattr(ens.perturb, "follower_offset", 0.0))
                                     or bool(getattr(ens.perturb, "follower_layout", False)))
    where = " (unperturbed; the run checks each member's own)" if perturbed else ""
    return spec, start_report(cfg, spec, pos, target, slot_of), where


def validate_start_warnings(cfg) -> list[str]:
    """The start's warnings (pairs in contact at t = 0) where the scenario measures proximity (a
    ``vehicle`` or ``safety`` section), else []. An ensemble whose members' starts differ
    (``ensemble.perturb.follower_offset`` or ``follower_layout``) is checked at its unperturbed
    start here, and each member at its own by the run."""
    got = _start(cfg)
    if got is None:
        return []
    spec, rep, where = got
    return start_warnings(cfg, spec, None, None, where=where, report=rep)


def validate_start_notes(cfg) -> list[str]:
    """The start's notes (the braking margin at the peak-speed bound, with ``safety``), else []."""
    got = _start(cfg)
    return [] if got is None else list(got[1].get("braking_notes", []))
