"""``safety: {method: cbf, ...}``: the barrier-function safety filter's section, spec and checks.

The filter (docs/collisions.md, "Safety filter (cbf)") replaces each agent's nominal input u_i of
(21) by the closest input that satisfies one higher-order braking-distance barrier constraint per
sensed neighbour (and the target), within the input box |u_c| <= ``max_accel``. This module holds

* :class:`CbfSafetyConfig`, the section's form with ``method: cbf`` (``method`` absent or
  ``potential`` is :class:`~.config.SafetyConfig`, today's push, unchanged);
* :data:`SafetyField`, the type of the scenario's ``safety`` (a union tagged by ``method``);
* :class:`CbfSpec`, the frozen numbers a backend filters with (``problem.features["cbf"]``), and
  :data:`PRM`, the kernels' parameter array by name;
* :func:`cbf_warnings`: the leader observer's gain margin (16) against the filtered input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np
from pydantic import Field

from ...config.fields import PosFloat, PosInt, StrictModel, is_map, tagged_union, tagger
from ...core.columns import Columns
from ...core.messages import number
from .config import SafetyConfig

__all__ = ["CbfSafetyConfig", "SafetyField", "CbfSpec", "PRM", "cbf_spec", "cbf_warnings",
           "scheme_refusal",
           "is_cbf", "sensing_radius", "DEFAULT_RATES", "DEFAULT_NEIGHBOURS"]

#: gamma_1, gamma_2, gamma_3 of the three linear class-K functions of the barrier, 1/s.
DEFAULT_RATES = (5.0, 10.0, 20.0)
#: Constraints kept per agent: the nearest sensed neighbours (ties: the smaller index).
DEFAULT_NEIGHBOURS = 8
#: The sensing radius, where ``sensing_radius`` is not given: this many d_s.
SENSING_FACTOR = 4.0


class CbfSafetyConfig(StrictModel):
    """``safety: {method: cbf, radius: d_s, max_accel: a_max, ...}`` (docs/collisions.md).

    ``radius`` d_s, m: the barrier's distance (no pair closer while the filter is feasible);
    ``max_accel`` a_max, m/s^2: the input box |u_x|, |u_y| <= a_max; ``sensing_radius`` m
    (default 4 d_s): neighbours farther away are not sensed; ``rates`` [gamma_1, gamma_2,
    gamma_3], 1/s: the barrier's three class-K rates (the roots of its characteristic polynomial); ``max_neighbours``: constraints
    kept per agent (the nearest); ``avoid_target``: the target is an obstacle (full
    responsibility); ``hold_integral``: the integral of (20) is held while the filter changes an
    agent's input; ``leader_priority``: the leader's input (21) is not filtered and each follower
    takes all of its pair with the leader (observer (16) then sees the paper's leader input).
    """

    method: Literal["cbf"]
    radius: PosFloat
    max_accel: PosFloat
    sensing_radius: Optional[PosFloat] = None
    rates: list[PosFloat] = Field(default_factory=lambda: list(DEFAULT_RATES),
                                  min_length=3, max_length=3)
    max_neighbours: PosInt = Field(default=DEFAULT_NEIGHBOURS, le=32)
    avoid_target: bool = True
    hold_integral: bool = True
    leader_priority: bool = False

    @property
    def cap(self) -> float:
        """The input bound a_max, m/s^2 (per axis)."""
        return float(self.max_accel)

    @property
    def sense(self) -> float:
        """The sensing radius, m (:func:`sensing_radius`)."""
        return sensing_radius(self)

    def scheme_errors(self, scheme: str) -> list[str]:
        """The refusal of a scheme the filter does not run with (:func:`scheme_refusal`)."""
        msg = scheme_refusal(scheme)
        return [] if msg is None else [msg]

    def own_errors(self) -> list[str]:
        """The section's own cross-check errors (:func:`cbf_errors`)."""
        return cbf_errors(self)


def _method(v):
    return v.get("method") if isinstance(v, dict) else getattr(v, "method", None)


#: The type of the scenario's ``safety``: the push (``method`` absent or ``potential``) or the
#: filter (``method: cbf``).
SafetyField = tagged_union(  # tags: the models' names (the wording names their keys)
    {"SafetyConfig": SafetyConfig, "CbfSafetyConfig": CbfSafetyConfig},
    tagger(CbfSafetyConfig=lambda v: is_map(v) and _method(v) == "cbf",
           SafetyConfig=lambda v: is_map(v) and _method(v) in (None, "potential")),
    "{radius, gain, ...} (method: potential, the push) or {method: cbf, radius, max_accel, ...} "
    "(the safety filter); safety.method is potential or cbf")


def is_cbf(safety) -> bool:
    """Whether a validated ``safety`` section is the filter's."""
    return isinstance(safety, CbfSafetyConfig)


def sensing_radius(safety: CbfSafetyConfig) -> float:
    """The filter's sensing radius, m (``sensing_radius``, default 4 d_s)."""
    s = safety.sensing_radius
    return SENSING_FACTOR * float(safety.radius) if s is None else float(s)


#: The kernels' parameter array (float64) by name: ``cbf_prm[PRM.amax]``.
PRM = Columns("cbf", ("radius", "amax", "sense2", "c0", "c1", "c2", "kmax", "target", "hold",
                      "r", "lead"))


@dataclass(frozen=True)
class CbfSpec:
    """The filter's numbers (``problem.features["cbf"]``).

    Attributes
    ----------
    radius : float
        d_s, m.
    max_accel : float
        a_max, m/s^2 (the box).
    sensing_radius : float
        m.
    rates : tuple of float
        (gamma_1, gamma_2, gamma_3), 1/s.
    max_neighbours : int
        Constraints kept per agent from its neighbours.
    include_target : bool
        Whether the target is an obstacle.
    hold_integral : bool
        Whether the integral of (20) is held while the filter changes u_i.
    leader_priority : bool
        Whether the leader (row 0) is unfiltered, its followers taking all of each pair.
    r : float
        The actuator constant of (1), 1/s.
    """

    radius: float
    max_accel: float
    sensing_radius: float
    rates: tuple
    max_neighbours: int
    include_target: bool
    hold_integral: bool
    r: float
    leader_priority: bool = False

    def coefficients(self) -> tuple:
        """(c0, c1, c2) of (s + gamma_1)(s + gamma_2)(s + gamma_3) = s^3 + c2 s^2 + c1 s + c0."""
        g1, g2, g3 = self.rates
        return g1 * g2 * g3, g1 * g2 + g1 * g3 + g2 * g3, g1 + g2 + g3

    def params(self) -> np.ndarray:
        """The kernels' parameter array (:data:`PRM`)."""
        c0, c1, c2 = self.coefficients()
        return PRM.pack(radius=self.radius, amax=self.max_accel,
                        sense2=self.sensing_radius ** 2, c0=c0, c1=c1, c2=c2,
                        kmax=self.max_neighbours, target=1.0 if self.include_target else 0.0,
                        hold=1.0 if self.hold_integral else 0.0, r=self.r,
                        lead=1.0 if self.leader_priority else 0.0)


def cbf_spec(cfg) -> Optional[CbfSpec]:
    """The :class:`CbfSpec` of a validated scenario; None unless ``safety.method`` is cbf."""
    s = getattr(cfg, "safety", None)
    if not is_cbf(s):
        return None
    return CbfSpec(radius=float(s.radius), max_accel=float(s.max_accel),
                   sensing_radius=sensing_radius(s), rates=tuple(float(g) for g in s.rates),
                   max_neighbours=int(s.max_neighbours), include_target=bool(s.avoid_target),
                   hold_integral=bool(s.hold_integral), r=float(cfg.model.r),
                   leader_priority=bool(s.leader_priority))


def scheme_refusal(scheme: str) -> Optional[str]:
    """Why the filter does not run with ``scheme`` (None: it does; ``auto`` resolves to
    explicit for it, :mod:`ti_encircle.problem.scheme_choice`)."""
    if scheme in ("explicit", "auto"):
        return None
    return (f"safety.method: cbf runs with the explicit scheme only (integration.scheme is "
            f"{scheme}): the implicit step solves the sign term of (21) with the input inside its "
            f"projection, where the filter's programme does not fit; set integration.scheme: "
            f"explicit (or auto), or use safety.method: potential")


def cbf_errors(safety: CbfSafetyConfig) -> list[str]:
    """The filter's own cross-check errors: the sensing radius above d_s."""
    errs = []
    if sensing_radius(safety) <= float(safety.radius):
        errs.append(f"safety.sensing_radius: {number(sensing_radius(safety))} m is not above "
                    f"safety.radius ({number(safety.radius)} m): a neighbour would be sensed only "
                    f"inside the barrier; give safety.sensing_radius > {number(safety.radius)}, "
                    f"e.g. {number(SENSING_FACTOR * float(safety.radius))}")
    return errs


def cbf_warnings(cfg) -> list[str]:
    """The ``validate`` warning of the leader observer (16) under the filter.

    The filtered input of the leader lies in the box |u_0,c| <= a_max whenever the filter is
    feasible, so the observers' sign gains dominate it when kappa_a,min > r a_max (the issue's
    kappa > r (u0bar + a_max) for an input added to the nominal one; here the filter's output
    replaces the nominal input, which it never exceeds). Steps where the box is relaxed
    (infeasible, counted) are outside this bound."""
    s = getattr(cfg, "safety", None)
    if not is_cbf(s) or cfg.followers.count < 1 or s.leader_priority:
        return []  # with leader_priority the leader's input is (21) itself
    from ...core.gains import observer_gains

    kappa = observer_gains(cfg)["kappa"]
    k_min = float(np.min(np.atleast_2d(np.asarray(kappa, float))[-1]))
    r = float(cfg.model.r)
    load = r * float(s.max_accel)
    if k_min > load:
        return []
    return [f"observers.leader.kappa: the a level's smallest gain {number(k_min)} does not "
            f"exceed r x safety.max_accel = {number(r)} x {number(s.max_accel)} = "
            f"{number(load)}: the leader's filtered input may reach a_max on each axis, which "
            f"the leader observer (16) must dominate (docs/collisions.md, 'Safety filter (cbf)'); "
            f"raise kappa's a level above {number(load)} or lower safety.max_accel below "
            f"{number(k_min / r) if math.isfinite(k_min) else 'it'}"]
