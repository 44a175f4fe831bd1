"""Which discrete scheme a run uses: explicit Euler's chattering band, ``integration.scheme: auto``.

Explicit Euler on the sign terms of (9) and (16) leaves a band in the observer errors instead of
0 (docs/model.md, "The chattering band"). :func:`chattering_band` estimates it from the step, the
sign gains and the graph, with a formula calibrated against explicit runs (docs/model.md gives it
with its accuracy)::

    band ~ C_BAND * dt * g_eff * sqrt(mean_i sum_j |H_ij|) / lambda_min(H)

``g_eff = sqrt(mean_i g_i * max_i g_i)`` for the sign gain g of a level (beta of (9), kappa of
(16)), the largest over the three levels. :func:`choose_scheme` resolves ``auto``: explicit only
where the estimate is below ``settle_tol / BAND_MARGIN``, otherwise implicit; an explicitly
requested explicit run above that gets a warning. Pure NumPy; no Taichi.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["C_BAND", "BAND_MARGIN", "SchemeChoice", "chattering_band", "choose_scheme",
           "solver_warnings"]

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
        ``integration.scheme`` as configured: ``auto``, ``explicit`` or ``implicit``.
    scheme : str
        ``explicit`` or ``implicit``.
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

    def to_dict(self) -> dict:
        return {"requested": self.requested, "scheme": self.scheme, "reason": self.reason,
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
        to at ``integration.dt``, once the observers have converged.
    """
    from ..core.gains import observer_gains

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
    choice.warnings = list(choice.warnings) + maneuver_warnings(cfg, observer_gains(cfg))
    choice.warnings += f32_warnings(cfg)  # issue 18: where float32 storage decides the result
    return choice


def _choose(cfg, topology) -> SchemeChoice:
    requested = str(cfg.integration.scheme)
    tol = float(cfg.metrics.settle_tol)
    band = chattering_band(cfg, topology)
    worst = max(band.values())
    limit = tol / BAND_MARGIN
    dt = float(cfg.integration.dt)
    text = f"explicit Euler's estimated chattering band at dt = {dt:g} s is {worst:.2g}"
    if requested == "implicit":
        return SchemeChoice(requested, "implicit", "requested (integration.scheme: implicit)", band)
    if requested == "sampled":
        return SchemeChoice(requested, "sampled", "requested (integration.scheme: sampled)", band)
    if requested == "explicit":
        warnings = []
        if worst >= limit:
            dt_ok = dt * limit / worst
            warnings.append(
                f"{text}, {'above' if worst >= tol else 'within 10x of'} metrics.settle_tol = "
                f"{tol:g}: the settling times and final observer errors may be the integrator's "
                f"band, not the observers; use integration.scheme: implicit (or auto), or "
                f"integration.dt <= {dt_ok:.1g}")
        return SchemeChoice(requested, "explicit", "requested (integration.scheme: explicit)",
                            band, warnings)
    if worst < limit:
        return SchemeChoice(requested, "explicit",
                            f"auto: {text}, below settle_tol / {BAND_MARGIN:g} = {limit:.2g}", band)
    return SchemeChoice(requested, "implicit",
                        f"auto: {text}, not below settle_tol / {BAND_MARGIN:g} = {limit:.2g}; the "
                        "implicit scheme has no band", band)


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
