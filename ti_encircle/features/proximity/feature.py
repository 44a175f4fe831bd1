"""``vehicle`` and ``safety``: distances measured every step, and the avoidance push."""

from __future__ import annotations

from ..base import Feature

__all__ = ["Proximity", "PROXIMITY_PER_STEP_MIN_AGENTS"]

#: ``integration.launch: auto`` runs one swarm (no ensemble) whose only launch-relevant feature is
#: proximity in the per-step launch from this many agents on (with the grid's parallel passes).
#: Measured (the bench's ring case, avoidance, the machine shared, 2026-12-15): 8.8 ms/step fused
#: against 13.0 per-step at 10^4 followers, 226 against 53 at 10^5; between them not measured.
PROXIMITY_PER_STEP_MIN_AGENTS = 50_000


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
        return cfg.vehicle is not None or cfg.safety is not None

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

    @classmethod
    def summary(cls, result):
        from .report import collision_summary

        col = collision_summary(result.stats, result.config, result.dt)
        return None if col is None else {"collisions": col}

    @classmethod
    def member_summary(cls, result, member):
        from .report import member_collisions

        col = member_collisions(result.stats, result.config, result.problem.dt, member)
        return None if col is None else {"collisions": col}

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
