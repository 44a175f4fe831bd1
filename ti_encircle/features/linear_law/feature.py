"""``controller.law: linear``: the linear baseline law (docs/laws.md)."""

from __future__ import annotations

from ..base import Feature
from .spec import spec_from_config

__all__ = ["LinearLaw"]


class LinearLaw(Feature):
    """Linear consensus observers in place of (9), (16) and a PD law in place of (20)-(21):
    the providers of ``observer_step`` and ``control_law``, in both backends. The explicit
    scheme only (the implicit step solves (9), (16) and (21) itself)."""

    name = "linear_law"
    path = "controller.law: linear"
    schemes = ("explicit",)
    cfg_optimization = {"fused_loop": False, "per_step": True}
    remedy = "set controller.law: song2022"
    taichi = "ti_encircle.features.linear_law.hooks"
    numpy = "ti_encircle.features.linear_law.numpy"

    @classmethod
    def spec(cls, cfg, problem):
        return spec_from_config(getattr(cfg, "controller", None))
