"""``controller.omega``: the ring of slots turns."""

from __future__ import annotations

from ..base import Feature

__all__ = ["Rotation"]


class Rotation(Feature):
    """Rotating slots: the leader's errors (18) against its turning slot, and the rotation's
    feed-forward in (21) (docs/maneuver.md)."""

    name = "rotation"
    path = "controller.omega"
    taichi = "ti_encircle.features.rotation.hooks"
    numpy = "ti_encircle.features.rotation.numpy"

    @classmethod
    def in_config(cls, cfg) -> bool:
        return float(getattr(cfg.controller, "omega", 0.0)) != 0.0

    @classmethod
    def spec_of(cls, problem):
        return float(problem.omega) if problem.omega != 0.0 else None

    # -- the results (features/base.py): the slot angles' figure ----------------------------------
    figure_names = ("slot_angles",)

    @classmethod
    def figures(cls, result, columns=2):
        from .figures import rotation_figures

        return rotation_figures(result, cls.figure_names[0], columns)
