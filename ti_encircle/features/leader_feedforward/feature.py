"""``controller.leader_feedforward``: the followers' (21) adds R_i u^_0."""

from __future__ import annotations

from ..base import Feature

__all__ = ["LeaderFeedforward"]


class LeaderFeedforward(Feature):
    """Each follower adds its slot's rotation of the leader-observer's acceleration estimate to
    (21) (docs/model.md, "Leader feed-forward")."""

    name = "leader_feedforward"
    path = "controller.leader_feedforward"
    # a few lines of (21): the per-step instance keeps the optimisation on
    cfg_optimization = {"fused_loop": False, "per_step": True}
    taichi = "ti_encircle.features.leader_feedforward.hooks"
    numpy = "ti_encircle.features.leader_feedforward.numpy"

    @classmethod
    def in_config(cls, cfg) -> bool:
        return bool(getattr(cfg.controller, "leader_feedforward", False))

    @classmethod
    def spec_of(cls, problem):
        return True if problem.leader_feedforward else None
