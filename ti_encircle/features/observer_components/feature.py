"""``output.observer_components``: the observers' per-level, per-axis errors recorded."""

from __future__ import annotations

from ..base import Feature

__all__ = ["ObserverComponents"]


class ObserverComponents(Feature):
    """Records (9) phi - x_T and (16) hat - x_0 per level and axis at every recorded step."""

    name = "observer_components"
    path = "output.observer_components"
    # a short record hook: the instance keeps Taichi's optimisation on (as the plain kernels)
    cfg_optimization = {"fused_loop": True, "per_step": True}
    taichi = "ti_encircle.features.observer_components.hooks"
    numpy = "ti_encircle.features.observer_components.numpy"

    @classmethod
    def in_config(cls, cfg) -> bool:
        return bool(getattr(cfg.output, "observer_components", False))

    @classmethod
    def spec_of(cls, problem):
        return True if problem.observer_components else None

    # -- the results (features/base.py): the component figures (Figs. 3-4 per level and axis) ----
    figure_names = ("target_observer_components", "leader_observer_components")

    @classmethod
    def figures(cls, result, columns=2):
        from .figures import component_figures

        return component_figures(result, cls.figure_names, columns)
