"""``safety: {method: cbf, ...}``: the barrier-function safety filter (docs/collisions.md)."""

from __future__ import annotations

from ..base import Feature

__all__ = ["SafetyFilter"]


class SafetyFilter(Feature):
    """Each agent's input (21) replaced by the closest one that keeps every sensed pair (and the
    target) outside ``safety.radius`` by a third-order barrier, within the input box
    ``safety.max_accel`` (:mod:`.cbf`). Needs the proximity grid (its neighbour lists) and the
    explicit scheme."""

    name = "cbf"
    path = "safety.method: cbf"
    requires = ("proximity",)
    schemes = ("explicit",)
    # the per-step instance (proximity + cbf) with Taichi's CFG optimisation, as proximity's
    cfg_optimization = {"fused_loop": False, "per_step": True}
    taichi = "ti_encircle.features.proximity.cbf_hooks"
    numpy = "ti_encircle.features.proximity.numpy_cbf"

    @classmethod
    def spec(cls, cfg, problem):
        from .cbf_config import cbf_spec

        return cbf_spec(cfg)

    @classmethod
    def refusal(cls, spec, scheme, launch):
        from .cbf_config import scheme_refusal

        return scheme_refusal(scheme)

    @classmethod
    def config_warnings(cls, cfg):
        from .cbf_config import cbf_warnings

        return cbf_warnings(cfg)  # the leader observer's gain margin (16)
