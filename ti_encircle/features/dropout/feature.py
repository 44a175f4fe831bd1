"""``communication.dropout``: followers leaving (and the slots reassigned)."""

from __future__ import annotations

from ..base import Feature

__all__ = ["Dropout"]


class Dropout(Feature):
    """Followers drop out at given times; their links carry nothing from then on. Its device
    work is inside the communication stage (the per-link delivery), its host work the slot
    reassignment between chunks (:mod:`ti_encircle.features.communication.hooks`)."""

    name = "dropout"
    path = "communication.dropout"
    requires = ("communication",)
    schemes = ("explicit", "sampled")

    @classmethod
    def in_config(cls, cfg) -> bool:
        comm = cfg.communication
        return comm is not None and not comm.is_perfect() and comm.dropout is not None

    @classmethod
    def spec_of(cls, problem):
        return None if problem.comm is None else problem.comm.dropout

    @classmethod
    def refusal(cls, spec, scheme, launch):
        return None  # communication's message names dropout

    # -- the results (features/base.py): the agents still flying; the report is communication's
    @classmethod
    def flying(cls, result, at_end=False):
        from ..communication.report import flying_at_end, flying_by_sample

        if at_end:
            return flying_at_end(result.config, result.n_steps)
        return flying_by_sample(result.config, result.t, result.dt)
