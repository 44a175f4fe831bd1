"""``vehicle.max_accel``: actuator saturation, ``|u_i| <= u_max`` (docs/laws.md, "Saturation")."""

from __future__ import annotations

from ..base import Feature
from .spec import spec_from_config

__all__ = ["Saturation"]


class Saturation(Feature):
    """Every agent's input, after the law (21) (or the law ``controller.law`` names), its
    feed-forward terms and a safety filter, scaled back onto the disk ``|u| <= u_max`` (by
    norm: a quadrotor's tilt bounds the norm of its horizontal acceleration); the integral of
    (20) is held while an agent is saturated (anti-windup). The explicit scheme only (the
    implicit step solves (21) itself)."""

    name = "saturation"
    path = "vehicle.max_accel"
    schemes = ("explicit",)
    # never with Taichi's CFG optimisation: with it, Taichi 1.7.4 compiled the per-step instance
    # so that the plant got the unsaturated input while the recorded u was the saturated one
    # (measured against the NumPy reference, tests/test_laws.py)
    cfg_optimization = {"fused_loop": False, "per_step": False}
    remedy = "remove vehicle.max_accel"
    taichi = "ti_encircle.features.saturation.hooks"
    numpy = "ti_encircle.features.saturation.numpy"

    @classmethod
    def spec(cls, cfg, problem):
        return spec_from_config(getattr(cfg, "vehicle", None))
