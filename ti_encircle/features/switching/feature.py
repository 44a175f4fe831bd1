"""``communication.switching``: the graph switching during a run."""

from __future__ import annotations

from ..base import Feature

__all__ = ["Switching", "MAX_SCHEDULE_GRAPHS"]

#: The most graphs of a schedule the sampled scheme takes (one bit each of an int64 mask of the
#: links, ``problem/sampling.py``).
MAX_SCHEDULE_GRAPHS = 62


class Switching(Feature):
    """The graph changes at switch times; the kernels' CSR arrays are replaced between chunks
    by the communication stage's host hook."""

    name = "switching"
    path = "communication.switching"
    requires = ("communication",)
    schemes = ("explicit", "sampled")  # both kinds (docs/sampled.md)
    sampled_exchange = True

    @classmethod
    def in_config(cls, cfg) -> bool:
        comm = cfg.communication
        return comm is not None and comm.switching is not None

    @classmethod
    def spec_of(cls, problem):
        return None if problem.comm is None else problem.comm.switching

    @classmethod
    def config_refusal(cls, cfg, scheme):
        sw = cfg.communication.switching
        if scheme == "sampled" and getattr(sw, "kind", None) == "schedule":
            if len(sw.graphs) > MAX_SCHEDULE_GRAPHS:
                return (f"communication.switching.graphs: {len(sw.graphs)} graphs; the sampled "
                        f"scheme takes at most {MAX_SCHEDULE_GRAPHS} (repeat fewer graphs, or "
                        "set integration.scheme: explicit)")
        return cls.refusal(sw, scheme, None)

    @classmethod
    def refusal(cls, spec, scheme, launch):
        if scheme not in cls.schemes:
            return ("communication.switching: switching graphs run with the explicit scheme only "
                    f"(this run resolved integration.scheme to {scheme}); set integration.scheme: "
                    "explicit, or remove communication.switching")
        return None
