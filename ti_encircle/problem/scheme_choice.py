"""Which discrete scheme a run uses: explicit Euler's chattering band, ``integration.scheme: auto``.

Explicit Euler on the sign terms of (9) and (16) leaves a band in the observer errors instead of
0 (docs/model.md, "The chattering band"). :func:`chattering_band` estimates it from the step, the
sign gains and the graph, with a formula calibrated against explicit runs (docs/model.md gives it
with its accuracy)::

    band ~ C_BAND * dt * g_eff * sqrt(mean_i sum_j |H_ij|) / lambda_min(H)

``g_eff = sqrt(mean_i g_i * max_i g_i)`` for the sign gain g of a level (beta of (9), kappa of
(16)), the largest over the three levels. :func:`choose_scheme` resolves ``auto`` and never to a
scheme a section of the configuration refuses: with imperfect links the sampled exchange (where
the engine has it); else explicit only where the estimate is below ``settle_tol / BAND_MARGIN``,
otherwise the implicit scheme (the continuous-time limit). An explicit run above that gets a
warning whose advice names only schemes the sections accept and a dt only where it is practical.
:func:`scheme_label` is how every output names the scheme. Pure NumPy; no Taichi.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["C_BAND", "BAND_MARGIN", "SCHEME_MEANING", "SchemeChoice", "chattering_band",
           "choose_scheme", "scheme_label", "solver_warnings"]

#: Constant of the band estimate, fitted to explicit runs (docs/model.md, "Choosing the scheme").
C_BAND = 0.9
#: "Well below": explicit Euler is chosen (or runs without a warning) only where the estimated
#: band is below settle_tol / BAND_MARGIN.
BAND_MARGIN = 10.0


@dataclass
class SchemeChoice:
    """The scheme a run uses and why (``summary.json``: ``scheme_choice`` and ``warnings``).

    Attributes
    ----------
    requested : str
        ``integration.scheme`` as configured: ``auto``, ``explicit``, ``implicit``, ...
    scheme : str
        The scheme that runs (never one a section of the configuration refuses).
    reason : str
        One sentence.
    band : dict
        Estimated explicit band of each observer (m, the units of the observer error):
        ``target_observer``, ``leader_observer``.
    warnings : list of str
    """

    requested: str
    scheme: str
    reason: str
    band: dict
    warnings: list = field(default_factory=list)

    #: ``scheme_label`` of the run (set by :func:`choose_scheme`)
    label: str = ""

    @property
    def meaning(self) -> str:
        """What the scheme is: ``explicit Euler``, ``continuous-time limit``, ``sampled exchange``."""
        return SCHEME_MEANING.get(self.scheme, self.scheme)

    def to_dict(self) -> dict:
        return {"requested": self.requested, "scheme": self.scheme, "meaning": self.meaning,
                "label": self.label or scheme_label(self.scheme), "reason": self.reason,
                "explicit_band_estimate": dict(self.band), "band_margin": BAND_MARGIN}


def _effective_gain(g: np.ndarray) -> float:
    """``max over levels of sqrt(mean_i g * max_i g)``; g of shape (3, M) (levels p, v, a)."""
    g = np.asarray(g, dtype=np.float64).reshape(3, -1)
    return float(np.max(np.sqrt(g.mean(axis=1) * g.max(axis=1))))


def chattering_band(cfg, topology) -> dict[str, float]:
    """Estimated width of explicit Euler's chattering band of each observer, m.

    Parameters
    ----------
    cfg : ScenarioConfig
    topology : Topology

    Returns
    -------
    dict
        ``target_observer`` (gains beta of (9)) and ``leader_observer`` (kappa of (16)): the
        estimated largest observer error (max over followers and levels) explicit Euler settles
        to at ``integration.dt``, once the observers have converged; 0 for both with
        ``controller.law: linear`` (its observers have no sign term: no band, docs/laws.md).
    """
    from ..core.gains import observer_gains

    if getattr(cfg.controller, "law", "song2022") == "linear":
        return {"target_observer": 0.0, "leader_observer": 0.0}

    g = observer_gains(cfg)
    dt = float(cfg.integration.dt)
    m = int(cfg.followers.count)
    row_abs_mean = float((2.0 * topology.n_edges * 2.0 + np.sum(topology.a0)) / max(1, m))
    graph = math.sqrt(row_abs_mean) / float(topology.lambda_min_h)
    return {
        "target_observer": C_BAND * dt * _effective_gain(g["beta"]) * graph,
        "leader_observer": C_BAND * dt * _effective_gain(g["kappa"]) * graph,
    }


def choose_scheme(cfg, topology) -> SchemeChoice:
    """Resolve ``integration.scheme`` (``auto`` included) for a configuration and its graph.

    Its ``warnings`` also carry those of a maneuvering target or a rotating ring
    (:func:`ti_encircle.features.target_input.config.maneuver_warnings`: gains below the input's margin), so
    that ``validate`` prints them and ``summary.json`` keeps them.

    Parameters
    ----------
    cfg : ScenarioConfig
    topology : Topology

    Returns
    -------
    SchemeChoice
    """
    from ..features.target_input.config import maneuver_warnings
    from .precision_limits import f32_warnings
    from ..core.gains import observer_gains

    choice = _choose(cfg, topology)
    choice.label = scheme_label(choice.scheme, cfg)
    choice.warnings = list(choice.warnings) + maneuver_warnings(cfg, observer_gains(cfg))
    choice.warnings += f32_warnings(cfg)  # issue 18: where float32 storage decides the result
    return choice


#: What each scheme is, as every output names it (summary, summary.json, figures, docs/model.md).
SCHEME_MEANING = {
    "explicit": "explicit Euler",
    "implicit": "continuous-time limit",
    "sampled": "sampled exchange",
}
#: Printed advice names a smaller dt only up to this many times the configured steps.
DT_ADVICE_MAX_FACTOR = 100.0


def scheme_label(scheme: str, cfg=None) -> str:
    """How outputs name a scheme: ``explicit Euler, dt = 0.001 s``, ``continuous-time limit
    (implicit, dt = 0.001 s)``, ``sampled exchange at T_s = 0.01 s``.

    The implicit scheme solves the sign inclusion of (9), (16) coupled over the whole graph at
    every step: information crosses the graph within one step, which no exchange of messages can
    do, so its results are the protocol's continuous-time limit, not a sampled swarm
    (docs/model.md, "What each scheme is").
    """
    meaning = SCHEME_MEANING.get(scheme, scheme)
    dt = None if cfg is None else float(cfg.integration.dt)
    if scheme == "sampled":
        comm = None if cfg is None else getattr(cfg, "communication", None)
        period = getattr(comm, "period", None) if comm is not None else None
        ts = dt if period is None else float(period)
        return meaning if ts is None else f"{meaning} at T_s = {ts:g} s"
    at = "" if dt is None else f"dt = {dt:g} s"
    if scheme == "implicit":
        return f"{meaning} (implicit{', ' + at if at else ''})"
    return f"{meaning}{', ' + at if at else ''}"


def _refusing(cfg, scheme: str) -> list[str]:
    """What the configuration refuses with ``scheme``: its features' refusals and a launch the
    scheme lacks (the engine's words, :func:`ti_encircle.problem.launch_choice.launch_error`)."""
    from ..features.registry import config_refusals
    from .launch_choice import launch_error

    from ..errors import ConfigError
    from .sampling import sampled_spec

    launch = launch_error(str(getattr(cfg.integration, "launch", "auto")), scheme)
    try:  # communication.period / trigger under another scheme
        sampled_spec(cfg, scheme)
        exchange = []
    except ConfigError as exc:
        exchange = list(exc.errors)
    return config_refusals(cfg, scheme) + ([launch] if launch else []) + exchange


def _auto_order(cfg, band_ok: bool) -> list[str]:
    """The schemes ``auto`` tries, best first: with imperfect links the sampled exchange (what a
    swarm of vehicles does with them); else explicit Euler where its band is well below the
    tolerance, the continuous-time limit where it is not."""
    from ..features.base import SCHEMES

    comm = getattr(cfg, "communication", None)
    linked = comm is not None and (not comm.is_perfect() or comm.period is not None
                                   or comm.trigger is not None)
    order = (["sampled"] if linked else []) + (["explicit", "implicit"] if band_ok
                                                else ["implicit", "sampled", "explicit"])
    return [s for i, s in enumerate(order) if s in SCHEMES and s not in order[:i]]


def _band_warning(text: str, worst: float, tol: float, limit: float, dt: float, cfg,
                  scheme: str) -> str:
    """The warning of an explicit run whose band is not well below ``tol``; it recommends only
    schemes the configuration's sections accept, and a dt only where it is practical."""
    from ..features.base import SCHEMES

    # the first accepted of the schemes without explicit Euler's band (not both: one answer)
    fixes = [f"integration.scheme: {s}" for s in ("implicit", "sampled")
             if s in SCHEMES and s != scheme and not _refusing(cfg, s)][:1]
    dt_ok = dt * limit / worst
    factor = dt / dt_ok
    if factor <= DT_ADVICE_MAX_FACTOR:
        fixes.append(f"integration.dt <= {dt_ok:.1g} ({factor:.2g}x the steps)")
    advice = ("; use " + ", or ".join(fixes)) if fixes else ""
    if factor > DT_ADVICE_MAX_FACTOR:
        advice += (f"{';' if not fixes else ','} a dt small enough ({dt_ok:.1g} s, {factor:.2g}x "
                   "the steps) is not practical")
    return (f"{text}, {'above' if worst >= tol else 'within 10x of'} metrics.settle_tol = "
            f"{tol:g}: the settling times and final observer errors may be the integrator's "
            f"band, not the observers{advice}")


def _choose(cfg, topology) -> SchemeChoice:
    from ..errors import ConfigError

    requested = str(cfg.integration.scheme)
    tol = float(cfg.metrics.settle_tol)
    band = chattering_band(cfg, topology)
    worst = max(band.values())
    limit = tol / BAND_MARGIN
    dt = float(cfg.integration.dt)
    text = f"explicit Euler's estimated chattering band at dt = {dt:g} s is {worst:.2g}"
    if requested != "auto":
        refused = _refusing(cfg, requested)
        if refused:
            raise ConfigError(refused)
        warnings = ([_band_warning(text, worst, tol, limit, dt, cfg, requested)]
                    if requested == "explicit" and worst >= limit else [])
        return SchemeChoice(requested, requested,
                            f"requested (integration.scheme: {requested})", band, warnings)
    band_ok = worst < limit
    order = _auto_order(cfg, band_ok)
    refused = {s: _refusing(cfg, s) for s in order}
    allowed = [s for s in order if not refused[s]]
    if not allowed:
        raise ConfigError([m for s in order for m in refused[s]])
    scheme = allowed[0]
    skipped = [s for s in order[:order.index(scheme)]]
    rel = "below" if band_ok else "not below"
    why = {"explicit": f"{text}, {rel} settle_tol / {BAND_MARGIN:g} = {limit:.2g}",
           "implicit": f"{text}, {rel} settle_tol / {BAND_MARGIN:g} = {limit:.2g}; the "
                       "implicit scheme has no band",
           "sampled": "the communication section sets how agents exchange messages (imperfect "
                      "links, a period or a trigger): each agent exchanges them once per "
                      "communication.period"}[scheme]
    if skipped:
        why += "; not " + ", not ".join(skipped) + " (refused by a section of the configuration)"
    warnings = ([_band_warning(text, worst, tol, limit, dt, cfg, scheme)]
                if scheme == "explicit" and not band_ok else [])
    return SchemeChoice(requested, scheme, f"auto: {why}", band, warnings)


def solver_warnings(stats, implicit_tol: float, max_sweeps: int) -> list[str]:
    """A warning where implicit steps stopped at ``integration.implicit_max_sweeps`` (issue 28).

    Such a step's observers are not the implicit scheme's solution: the run may be far from the
    one it claims to be (measured: a ring of 1,000 followers whose every step stopped at the cap
    ended 9.7e-2 m from the converged run). ``summary.json``'s ``warnings`` (and so the sweep rows)
    carry it, not only the printed summary.

    Parameters
    ----------
    stats : mapping
        The run's statistics (``unconverged_steps``, ``unconverged_max_change``: scalars for one
        run, (B,) arrays for an ensemble); explicit runs have none.
    implicit_tol : float
    max_sweeps : int

    Returns
    -------
    list of str
        Empty where every step converged (and for explicit runs).
    """
    if "unconverged_steps" not in stats:
        return []
    steps = np.asarray(stats["unconverged_steps"], dtype=np.int64)
    n = int(steps.sum())
    if n == 0:
        return []
    change = float(np.max(np.asarray(stats["unconverged_max_change"], dtype=np.float64)))
    members = f" (in {int(np.count_nonzero(steps))} of {steps.size} members)" if steps.ndim else ""
    return [f"implicit scheme: {n} steps{members} stopped at integration.implicit_max_sweeps = "
            f"{max_sweeps} before integration.implicit_tol = {implicit_tol:g} (largest last change "
            f"{change:.3g}): their observers are not the scheme's solution; raise "
            "implicit_max_sweeps or implicit_tol"]
