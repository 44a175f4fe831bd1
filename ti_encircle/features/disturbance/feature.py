"""``disturbance``: a bounded disturbance on each agent's acceleration input (docs/disturbance.md)."""

from __future__ import annotations

from ..base import Feature
from .config import DisturbanceConfig
from .spec import spec_from_config

__all__ = ["Disturbance"]


class Disturbance(Feature):
    """``a_i' = -r a_i + r (u_i + d_i(t))`` with ``|d_i| <= bound``, on the leader and every
    follower; the control (21) recorded is the controller's, without d."""

    name = "disturbance"
    sections = {"disturbance": DisturbanceConfig}
    cfg_optimization = {"fused_loop": False, "per_step": True}
    taichi = "ti_encircle.features.disturbance.hooks"
    numpy = "ti_encircle.features.disturbance.numpy"

    @classmethod
    def spec(cls, cfg, problem):
        return spec_from_config(getattr(cfg, "disturbance", None))
