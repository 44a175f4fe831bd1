"""Metrics of the control input u for comparing laws (issue 30): peak |u|, its total variation
(the cost of chattering), the time spent saturated, and success.

Pure functions over the recorded input ``u`` (R, N, 2), m/s^2, the input the plant (1) gets
before a disturbance (the law's output after its feed-forward terms, a safety filter and the
saturation ``vehicle.max_accel``). Everything is measured on the recorded samples, every
``integration.record_interval`` steps: with ``record_interval: 1`` the total variation is the sum
over every step; with a larger interval it is that of the sampled input (a lower bound: the
chattering between two samples is not seen), and the summary says at which interval it was
taken (``sample_interval_s``). The exact peak of the largest component over every sub-step is
``peak_abs_u`` of the summary, beside these.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SATURATED_RTOL", "CONTROL_METRICS", "control_metrics", "aggregate_control", "max_accel",
           "law_of"]

#: The ``control`` block's entries in every study's rows (``ti-encircle compare``'s CSV and JSON;
#: ``sweep`` keeps every entry of the summary).
CONTROL_METRICS = ("control.law", "control.peak_u_norm", "control.tv_u_max", "control.tv_u_mean",
                   "control.time_saturated_s", "control.success")

#: A sample counts as saturated where ``|u_i| >= u_max (1 - SATURATED_RTOL)`` (the scaling onto
#: the disk rounds to within a few ulps of u_max).
SATURATED_RTOL = 1e-9
#: Values of u (samples x agents) a chunk of :func:`control_metrics` reads at once.
CHUNK_VALUES = 1 << 20


def control_metrics(t, u, u_max: float | None, formation_settling: float | None,
                    law: str = "song2022") -> dict:
    """The ``control`` block of a run's (or one member's) ``summary.json``.

    Parameters
    ----------
    t : array_like, shape (R,)
        Recorded times, s.
    u : array_like, shape (R, N, 2)
        Recorded inputs, m/s^2.
    u_max : float or None
        ``vehicle.max_accel``, m/s^2 (None: no saturation, never saturated).
    formation_settling : float or None
        The formation's settling time, s (None: not settled within the horizon).
    law : str
        ``controller.law``, recorded in the block (docs/laws.md).

    Returns
    -------
    dict
        ``law``; ``peak_u_norm`` (max over samples and agents of ``|u_i|``, m/s^2);
        ``tv_u_max``, ``tv_u_mean`` (per agent ``sum_k |u_i(t_k) - u_i(t_{k-1})|``, m/s^2, the
        largest and the mean over agents); ``time_saturated_s`` (per agent the time of the
        samples at the bound, each counting until the next sample, s, the largest over agents;
        0 without saturation); ``max_accel`` (u_max or None); ``sample_interval_s`` (the
        interval of the samples measured, s); ``success`` (the formation settled within the
        horizon, :func:`~.settling.formation_settling`).
    """
    t = np.asarray(t, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    n_rec, n = u.shape[0], u.shape[1]
    peak, tv, sat = 0.0, np.zeros(n), np.zeros(n)
    dt = np.diff(t)
    rows = max(2, CHUNK_VALUES // max(1, n))  # samples per chunk: bounded temporaries
    for k0 in range(0, max(1, n_rec - 1), rows - 1):  # chunks overlap by one sample
        c = u[k0:k0 + rows]
        norm = np.hypot(c[..., 0], c[..., 1])  # (rows, N)
        peak = max(peak, float(np.max(norm, initial=0.0)))
        if c.shape[0] > 1:
            du = np.diff(c, axis=0)
            tv += np.hypot(du[..., 0], du[..., 1]).sum(axis=0)
            if u_max is not None:
                held = norm[:-1] >= float(u_max) * (1.0 - SATURATED_RTOL)
                sat += (held * dt[k0:k0 + c.shape[0] - 1, None]).sum(axis=0)
    interval = float(np.median(dt)) if n_rec > 1 else 0.0
    return {
        "law": str(law),
        "peak_u_norm": peak,
        "tv_u_max": float(np.max(tv, initial=0.0)),
        "tv_u_mean": float(np.mean(tv)) if tv.size else 0.0,
        "time_saturated_s": float(np.max(sat, initial=0.0)),
        "max_accel": None if u_max is None else float(u_max),
        "sample_interval_s": interval,
        "success": formation_settling is not None,
    }


def max_accel(cfg) -> float | None:
    """``vehicle.max_accel`` of a validated configuration, m/s^2 (None: no saturation)."""
    u_max = getattr(getattr(cfg, "vehicle", None), "max_accel", None)
    return None if u_max is None else float(u_max)


def law_of(cfg) -> str:
    """``controller.law`` of a validated configuration (``song2022`` before the key existed)."""
    return str(getattr(cfg.controller, "law", "song2022"))


def aggregate_control(blocks: list[dict]) -> dict:
    """An ensemble's ``control`` block from its members' (:func:`control_metrics`): ``law``,
    ``success_fraction``, and ``mean``, ``min``, ``q50``, ``max`` over the members of
    ``peak_u_norm``, ``tv_u_max`` and ``time_saturated_s``."""
    out: dict = {"law": blocks[0]["law"] if blocks else "song2022",
                 "success_fraction": float(np.mean([b["success"] for b in blocks])) if blocks
                 else 0.0}
    for k in ("peak_u_norm", "tv_u_max", "time_saturated_s"):
        v = np.array([b[k] for b in blocks], dtype=np.float64)
        out[k] = ({"mean": float(v.mean()), "min": float(v.min()), "q50": float(np.median(v)),
                   "max": float(v.max())} if v.size else {})
    return out
