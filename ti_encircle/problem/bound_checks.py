"""Whether the fixed-time bounds T1max (11) and T2max (17) apply to a run, and why (issue 28).

The bounds of Theorems 3.1 and 3.2 are printed formulas in lambda_min(H), N and the gains. Each
holds only under hypotheses the formula itself does not show:

* Assumption 2.1 (a fixed, connected follower graph with at least one follower pinned):
  lambda_min(H) > 0, checked when the bound is computed; imperfect communication (noise, delay,
  loss, dropout, switching graphs) leaves the fixed graph of the theorems, so neither bound applies.
* The gains of (11) and (17) positive (the configuration checks that).
* The unknown input each observer must absorb at its acceleration level. The target observer (9)
  carries the target's input ``-r u_T`` (zero for the paper's target (2)), so T1max needs
  ``beta_a,min > r sup|u_T|``. The leader observer (16) carries the leader's own input ``-r u_0``
  (Assumption 2.2: ``|u_0| <= u_bar_0``), so T2max needs ``kappa_a,min > r sup|u_0|``. ``sup|u_0|``
  is measured on the run: the largest component of the leader's control (21) over the recorded
  samples (a lower bound of the true sup, so a failed check is certain, a passed one is a check at
  the recorded samples). In the paper scenario ``kappa_a,min = 0.5`` against ``r max|u_0| = 11.4``:
  T2max = 75.6 s is a number, not a bound on that run.
* The corrected leader observer (16) (``-r``, docs/model.md erratum 2): with the printed ``+r`` the
  observer does not converge at all.

A bound whose hypothesis fails keeps its value in ``summary.json`` (``T1_max``, ``T2_max``) and is
flagged in ``bounds`` with ``applies: false`` and the reason; the printed summary, the sweep rows
and the figures say "does not apply". Pure NumPy; no Taichi.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["bound_checks", "bound_text", "does_not_apply"]

#: The keys of ``summary["bounds"]``, with the equation and the observer each belongs to.
BOUNDS = (("T1_max", "T1max (11)", "target observer (9)"),
          ("T2_max", "T2max (17)", "leader observer (16)"))


def _level_a_min(gains) -> float:
    g = np.asarray(gains, dtype=np.float64)
    return float(np.min(g[2] if g.ndim == 2 else g))


def _input_check(gain_name: str, gain: float, r: float, sup: float, what: str,
                 measured: bool) -> tuple[bool, str, dict]:
    load = r * sup
    margin = math.inf if load == 0.0 else gain / load
    facts = {f"{gain_name}_a_min": gain, "r_sup_input": load,
             "input_margin": None if math.isinf(margin) else margin,  # None: no input (JSON has no inf)
             "input": what, "input_measured": measured}
    how = "measured over the run's recorded samples" if measured else "of the configured input"
    sym = "kappa" if gain_name == "kappa" else "beta"
    if gain > load:
        why = (f"Assumption 2.2 holds: {sym}_a,min = {gain:.3g} > r sup|{what}| = {load:.3g} "
               f"({how}; margin {margin:.3g})" if load > 0 else
               f"no input to absorb ({what} = 0) and the gains of the bound are positive")
        return True, why, facts
    return False, (f"{sym}_a,min = {gain:.3g} <= r sup|{what}| = {load:.3g} ({how}): the sign gain "
                   f"does not dominate the input its acceleration level carries (Assumption 2.2; "
                   f"margin {margin:.3g}, needs > 1)"), facts


def bound_checks(cfg, lambda_min_h: float, t1: float, t2: float, u_leader) -> dict:
    """The ``bounds`` entry of ``summary.json``: each bound's value, whether it applies, and why.

    Parameters
    ----------
    cfg : ScenarioConfig
        The run's resolved configuration.
    lambda_min_h : float
        lambda_min(H) of its topology.
    t1, t2 : float
        T1max (11) and T2max (17), s.
    u_leader : array_like, shape (..., 2)
        The leader's control (21) at the recorded samples (any leading shape: (R, 2) for a run,
        (B, R, 2) for an ensemble), m/s^2.

    Returns
    -------
    dict
        ``{"T1_max": {...}, "T2_max": {...}}``, each with ``value`` (s), ``applies`` (bool),
        ``reason`` (str, ``"applies: ..."`` or ``"does not apply: ..."``), ``lambda_min_H`` and the input check's numbers (``beta_a_min`` or
        ``kappa_a_min``, ``r_sup_input`` (r sup|u|, m/s^3), ``input_margin`` (gain / r sup|u|; None without input),
        ``input``, ``input_measured``).
    """
    from ..features.target_input.config import input_encoding
    from ..features.target_input.model import input_sup
    from ..core.gains import observer_gains

    r = float(cfg.model.r)
    g = observer_gains(cfg)
    u0 = np.asarray(u_leader, dtype=np.float64)
    sup_u0 = float(np.nanmax(np.abs(u0))) if u0.size else 0.0
    sup_ut = float(np.max(input_sup(input_encoding(cfg), float(cfg.integration.t_final))))
    comm = getattr(cfg, "communication", None)
    common = None
    if not (math.isfinite(lambda_min_h) and lambda_min_h > 0):
        common = f"lambda_min(H) = {lambda_min_h:.3g} is not > 0 (Assumption 2.1)"
    elif comm is not None and not comm.is_perfect():
        common = ("the communication section (noise, delay, loss, dropout or switching) leaves the "
                  "fixed graph of Assumption 2.1 that the bounds assume")
    out = {}
    checks = (
        ("T1_max", t1, _input_check("beta", _level_a_min(g["beta"]), r, sup_ut, "u_T", False)),
        ("T2_max", t2, _input_check("kappa", _level_a_min(g["kappa"]), r, sup_u0, "u_0", True)),
    )
    for key, value, (ok, why, facts) in checks:
        if common is not None:
            ok, why = False, common
        elif key == "T2_max" and cfg.observers.leader.printed_plus_r:
            ok, why = False, ("observers.leader.printed_plus_r: the printed +r of (16) (docs/model.md "
                              "erratum 2) does not converge")
        if ok:  # say every hypothesis that held, not only the input margin
            why = (f"applies: {why}; lambda_min(H) = {lambda_min_h:.3g} > 0 on a fixed graph "
                   "(Assumption 2.1)")
        else:
            why = f"does not apply: {why}"
        out[key] = {"value": float(value), "applies": bool(ok), "reason": why,
                    "lambda_min_H": float(lambda_min_h), **facts}
    return out


def does_not_apply(summary: dict, key: str) -> bool:
    """Whether ``summary["bounds"][key]`` says the bound does not apply (False for old summaries)."""
    b = (summary.get("bounds") or {}).get(key)
    return b is not None and not b.get("applies", True)


def bound_text(summary: dict, key: str) -> str:
    """``"applies: ..."`` or ``"does not apply: ..."``, the bound's reason ('' if unknown)."""
    b = (summary.get("bounds") or {}).get(key)
    if b is None:
        return ""
    return b["reason"]
