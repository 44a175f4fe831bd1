"""``target.input``: the target maneuvers (model (2) with an input u_T)."""

from __future__ import annotations

from ..base import Feature

__all__ = ["TargetInput"]


class TargetInput(Feature):
    """The target's input u_T(t), its exact step over each (sub-)step (docs/maneuver.md)."""

    name = "target_input"
    path = "target.input"
    taichi = "ti_encircle.features.target_input.hooks"
    numpy = "ti_encircle.features.target_input.numpy"

    @classmethod
    def in_config(cls, cfg) -> bool:
        return cfg.target.input is not None

    @classmethod
    def spec_of(cls, problem):
        if problem.input_kind == 0:
            return None
        return (int(problem.input_kind), tuple(map(float, problem.input_coef)),
                tuple(map(float, problem.input_knots.ravel())))
