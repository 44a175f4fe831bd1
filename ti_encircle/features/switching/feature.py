"""``communication.switching``: the graph switching during a run."""

from __future__ import annotations

from ..base import Feature

__all__ = ["Switching"]


class Switching(Feature):
    """The graph changes at switch times; the kernels' CSR arrays are replaced between chunks
    by the communication stage's host hook."""

    name = "switching"
    path = "communication.switching"
    requires = ("communication",)
    schemes = ("explicit", "sampled")  # sampled: kind schedule only (docs/sampled.md)
    sampled_exchange = True

    @classmethod
    def in_config(cls, cfg) -> bool:
        comm = cfg.communication
        return comm is not None and comm.switching is not None

    @classmethod
    def spec_of(cls, problem):
        return None if problem.comm is None else problem.comm.switching

    @classmethod
    def refusal(cls, spec, scheme, launch):
        if scheme == "sampled" and getattr(spec, "kind", "schedule") == "proximity":
            return ("communication.switching: kind proximity runs with the explicit scheme only "
                    "(this run resolved integration.scheme to sampled, which takes kind: "
                    "schedule); set integration.scheme: explicit, or use a schedule")
        if scheme not in cls.schemes:
            return ("communication.switching: switching graphs run with the explicit scheme only "
                    f"(this run resolved integration.scheme to {scheme}); set integration.scheme: "
                    "explicit, or remove communication.switching")
        return None
