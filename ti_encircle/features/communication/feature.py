"""``communication``: noise, delay and packet loss on the links (and, through their own
registry entries, dropout and switching graphs)."""

from __future__ import annotations

from ..base import Feature

__all__ = ["Communication"]


class Communication(Feature):
    """Each follower's neighbour sums (9), (16) read what the links delivered
    (docs/communication.md)."""

    name = "communication"
    path = "communication"
    schemes = ("explicit", "sampled")
    # both instances with Taichi's CFG optimisation, as the perfect-link kernel: the fused one
    # then compiles fresh in about 27 s (9 s without), once a machine, and its steps are
    # 0.15-0.25 of a perfect step cheaper (experiments/bench/comm_cost/README.md, fourth pass)
    cfg_optimization = {"fused_loop": True, "per_step": True}
    sampled_exchange = True  # the sampled scheme's messages carry noise, loss, delay, dropout
    taichi = "ti_encircle.features.communication.hooks"
    numpy = "ti_encircle.features.communication.numpy_stage"

    @classmethod
    def in_config(cls, cfg) -> bool:
        comm = cfg.communication
        return comm is not None and not comm.is_perfect()

    @classmethod
    def spec_of(cls, problem):
        return problem.comm

    @classmethod
    def refusal(cls, spec, scheme, launch):
        if scheme not in cls.schemes:
            return ("communication: noise, delay, packet loss and dropout run with the explicit "
                    f"and sampled schemes only (this run resolved integration.scheme to {scheme});"
                    " set integration.scheme: sampled (or explicit), or remove the section")
        return None

    # -- the results (features/base.py): summary.json's ``communication``, its printed lines ----
    # A perfect section is off (the plain kernel runs) yet still reported, as perfect.
    # A sampled run also reports its message exchange (``exchange``, with or without the section).
    @classmethod
    def summary(cls, result):
        from .exchange_report import exchange_summary
        from .report import communication_summary

        return {**communication_summary(result.config, result.stats),
                **exchange_summary(result.config, result.stats)} or None

    @classmethod
    def ensemble_summary(cls, result):
        return cls.summary(result)

    @classmethod
    def report_lines(cls, summary):
        from .exchange_report import exchange_lines
        from .report import summary_lines

        return summary_lines(summary) + exchange_lines(summary)

    @classmethod
    def ensemble_report_lines(cls, summary):
        return cls.report_lines(summary)
