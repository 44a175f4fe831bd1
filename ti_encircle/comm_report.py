"""What a run reports about imperfect communication (issue 13): the ``communication`` block of
``summary.json`` and its line in the printed summary.

Built from the configuration and the backend's packet counts (``links_delivered``,
``links_sent`` of the run's statistics, over the steps 0 .. n_steps - 1 and every live directed
link: the follower graph's both directions and the pinned followers' leader links).
"""

from __future__ import annotations

import numpy as np

__all__ = ["communication_summary", "summary_lines"]


def communication_summary(config, stats: dict) -> dict:
    """``{"communication": {...}}`` for ``summary.json``, or ``{}`` without the section.

    Parameters
    ----------
    config : ScenarioConfig
    stats : dict
        The run's statistics; ``links_delivered`` and ``links_sent`` are ints (one run) or (B,)
        arrays (an ensemble). Absent for a section whose imperfections are all zero (that run
        takes the perfect graph's path).

    Returns
    -------
    dict
        ``perfect`` (bool), ``noise_std`` ({p, v, a}, m, m/s, m/s^2), ``loss`` (the model and
        its parameters, or None), ``expected_delivered_fraction`` (1 - the stationary loss
        rate), ``delivered_fraction`` (measured; for an ensemble its mean, min and max over the
        members) and ``packets`` ({delivered, sent}, summed over the members).
    """
    comm = getattr(config, "communication", None)
    if comm is None:
        return {}
    std = comm.noise.levels() if comm.noise is not None else np.zeros(3)
    loss = comm.loss.model_dump(mode="json") if comm.loss is not None else None
    out = {
        "perfect": bool(comm.is_perfect()),
        "noise_std": dict(zip("pva", (float(v) for v in std))),
        "loss": loss,
        "expected_delivered_fraction": 1.0 - (comm.loss.stationary_loss() if comm.loss else 0.0),
    }
    if "links_sent" in stats:
        d = np.atleast_1d(np.asarray(stats["links_delivered"], np.float64))
        s = np.atleast_1d(np.asarray(stats["links_sent"], np.float64))
        frac = np.divide(d, s, out=np.ones_like(d), where=s > 0)
        out["delivered_fraction"] = (float(frac[0]) if frac.size == 1 else
                                     {"mean": float(frac.mean()), "min": float(frac.min()),
                                      "max": float(frac.max())})
        out["packets"] = {"delivered": int(d.sum()), "sent": int(s.sum())}
    else:
        out["delivered_fraction"] = 1.0
    return {"communication": out}


def summary_lines(summary: dict) -> list[str]:
    """The printed summary's communication line ([] without the section)."""
    c = summary.get("communication")
    if not c:
        return []
    if c["perfect"]:
        return ["  communication: every imperfection zero (the perfect graph)"]
    std = c["noise_std"]
    loss = c["loss"]
    frac = c["delivered_fraction"]
    got = f"{frac:.4f}" if isinstance(frac, float) else (
        f"{frac['mean']:.4f} (members {frac['min']:.4f} .. {frac['max']:.4f})")
    return [f"  communication: noise sigma p/v/a = {std['p']:g}/{std['v']:g}/{std['a']:g}, "
            f"loss {loss['model'] if loss else 'none'}; delivered {got} of the packets "
            f"(expected {c['expected_delivered_fraction']:.4f})"]
