"""What a sampled run reports about its message exchange (docs/sampled.md): the ``exchange``
block of ``summary.json`` (and so of the sweep and compare rows) and its printed line.

Built from the configuration and the backend's count of messages (``messages_sent`` of the run's
statistics: the send events of every agent, leader included, over the steps 0 .. n_steps - 1).
A message is one agent's broadcast at one exchange instant, whatever number of links carry it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["exchange_summary", "exchange_lines"]


def exchange_summary(config, stats: dict) -> dict:
    """``{"exchange": {...}}`` for a sampled run's ``summary.json``, ``{}`` for the others.

    Parameters
    ----------
    config : ScenarioConfig
    stats : dict
        The run's statistics; ``messages_sent`` an int (one run) or a (B,) array (an ensemble).

    Returns
    -------
    dict
        ``period_s`` and ``period_steps`` (T_s), ``trigger`` (the section, or None: periodic),
        ``messages`` (summed over the members) and ``messages_per_agent_per_second``
        (``messages / (N t_final)``; for an ensemble its mean, min and max over the members),
        with ``periodic_messages_per_agent_per_second = 1 / T_s`` beside it.
    """
    if "messages_sent" not in stats:
        return {}
    integ = config.integration
    comm = getattr(config, "communication", None)
    dt, t_final = float(integ.dt), float(integ.t_final)
    period = float(comm.period) if comm is not None and comm.period is not None else dt
    steps = max(1, int(round(period / dt)))
    n_agents = int(config.followers.count) + 1
    sent = np.atleast_1d(np.asarray(stats["messages_sent"], np.float64))
    rate = sent / (n_agents * t_final)
    trig = None if comm is None or comm.trigger is None else comm.trigger.model_dump(mode="json")
    return {"exchange": {
        "period_s": steps * dt,
        "period_steps": steps,
        "trigger": trig,
        "messages": int(sent.sum()),
        "messages_per_agent_per_second": (float(rate[0]) if rate.size == 1 else
                                          {"mean": float(rate.mean()), "min": float(rate.min()),
                                           "max": float(rate.max())}),
        "periodic_messages_per_agent_per_second": 1.0 / (steps * dt),
    }}


def exchange_lines(summary: dict) -> list[str]:
    """The printed summary's exchange line ([] for a run that is not sampled)."""
    x = summary.get("exchange")
    if not x:
        return []
    r = x["messages_per_agent_per_second"]
    got = f"{r:.4g}" if isinstance(r, float) else (
        f"{r['mean']:.4g} (members {r['min']:.4g} .. {r['max']:.4g})")
    trig = x["trigger"]
    how = "periodic" if trig is None else (
        f"event-triggered, threshold {trig['constant']:g}" + (
            f" + {trig['decaying']:g} exp(-{trig['rate']:g} t)" if trig["decaying"] else ""))
    return [f"  exchange: T_s = {x['period_s']:g} s ({x['period_steps']} steps), {how}; "
            f"{got} messages per agent per second (periodic: "
            f"{x['periodic_messages_per_agent_per_second']:.4g})"]
