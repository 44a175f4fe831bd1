"""``vehicle`` and ``safety``: distances measured every step, and the avoidance push."""

from __future__ import annotations

from ..base import Feature

__all__ = ["Proximity", "PROXIMITY_PER_STEP_MIN_AGENTS"]

#: ``integration.launch: auto`` runs one swarm (no ensemble) whose only launch-relevant feature is
#: proximity in the per-step launch from this many agents on (with the grid's parallel passes).
#: Measured (the bench's ring case, avoidance, the machine shared, 2026-12-15): 8.8 ms/step fused
#: against 13.0 per-step at 10^4 followers, 226 against 53 at 10^5; between them not measured.
PROXIMITY_PER_STEP_MIN_AGENTS = 50_000
#: An ensemble's start warnings are written out for at most this many members (then counted).
SHOWN_MEMBERS = 3


class Proximity(Feature):
    """The closest approaches over every step and, with ``safety``, the push added to (21)
    (docs/collisions.md)."""

    name = "proximity"
    path = "vehicle/safety"
    # the fused kernels hold the whole grid (its compile with the optimisation took minutes); the
    # per-step kernel holds only the push, the grid running in its own parallel passes
    cfg_optimization = {"fused_loop": False, "per_step": True}
    taichi = "ti_encircle.features.proximity.hooks"
    numpy = "ti_encircle.features.proximity.numpy"

    @classmethod
    def in_config(cls, cfg) -> bool:
        from .config import proximity_enabled

        return proximity_enabled(cfg)

    @classmethod
    def spec_of(cls, problem):
        return problem.proximity

    @classmethod
    def prefers_launch(cls, problem):
        if problem.batch == 1 and problem.n_agents >= PROXIMITY_PER_STEP_MIN_AGENTS:
            return "per_step"
        return None

    # -- the results (features/base.py): summary.json's ``collisions``, the printed line --------
    # collisions before communication in summary.json; the line after the settling diagnosis
    summary_rank = -1
    report_place = "outcomes"
    #: the closest approach and the pairs in contact over time (docs/collisions.md)
    figure_names = ("collisions_over_time",)

    @classmethod
    def figures(cls, result, columns=2):
        from .figures import collision_figures

        return collision_figures(result, cls.figure_names[0], columns)

    @classmethod
    def summary(cls, result):
        from .report import collision_summary

        col = collision_summary(result.stats, result.config, result.dt)
        if col is None:
            return None
        start = cls.start_feasibility(result)
        return {"collisions": col, **({"feasibility": start} if start is not None else {})}

    @classmethod
    def member_summary(cls, result, member):
        from .report import member_collisions

        col = member_collisions(result.stats, result.config, result.problem.dt, member)
        if col is None:
            return None
        start = cls.start_feasibility(result, member)
        return {"collisions": col, **({"feasibility": start} if start is not None else {})}

    @classmethod
    def start_feasibility(cls, result, member=None):
        """The feasibility numbers of the run's start (:func:`.feasibility.start_report` of its
        first record, t = 0; ``member`` of an ensemble), kept on the result once computed; None
        where the run measures no proximity."""
        cache = result.__dict__.setdefault("_start_feasibility", {})
        if member not in cache:
            from .config import proximity_spec
            from .feasibility import start_report

            import numpy as np

            b = () if member is None else (member,)
            slot_of = None if result.slot_of is None else result.slot_of[b]
            agents, target = result.agents[b], result.target[b]
            rel = agents[:, :, 2:4] - target[:, None, 2:4]  # speeds relative to the target
            speed = float(np.nanmax(np.hypot(rel[..., 0], rel[..., 1]))) if rel.size else 0.0
            cache[member] = start_report(result.config, proximity_spec(result.config),
                                         agents[0, :, :2], target[0], slot_of, speed)
        return cache[member]

    @classmethod
    def result_warnings(cls, result):
        from .config import proximity_spec
        from .feasibility import start_warnings

        spec = proximity_spec(result.config)
        if spec is None:
            return []
        if result.agents.ndim == 3:
            return start_warnings(result.config, spec, None, None,
                                  report=cls.start_feasibility(result))
        out, members = [], []  # an ensemble: each member from its own start
        for b in range(result.agents.shape[0]):
            w = start_warnings(result.config, spec, None, None, where=f" of member {b}",
                               report=cls.start_feasibility(result, b))
            if w:
                members.append(b)
                out += w if len(members) <= SHOWN_MEMBERS else []
        if len(members) > SHOWN_MEMBERS:
            out.append(f"followers: {len(members) - SHOWN_MEMBERS} more members' starts warn as "
                       f"well (members {members[SHOWN_MEMBERS:][:20]}"
                       f"{'...' if len(members) > SHOWN_MEMBERS + 20 else ''}; summary.json: "
                       "members[b].feasibility)")
        return out

    @classmethod
    def ensemble_summary(cls, result):
        from .report import ensemble_collisions

        col = ensemble_collisions(result.stats, result.config, result.problem.dt)  # issue #11
        return None if col is None else {"collisions": col[1]}

    @classmethod
    def config_warnings(cls, cfg):
        from .config import collision_warnings

        return collision_warnings(cfg)  # the vehicles' spacing, with or without the sections

    @classmethod
    def report_lines(cls, summary):
        from .report import collision_line

        line = collision_line(summary)
        return [line] if line else []
