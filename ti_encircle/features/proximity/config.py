"""The configuration of collisions and avoidance (issue #11): vehicle size, safety, slot spacing.

Three sections, as pydantic models in the house style (unknown keys forbidden, messages with the
YAML path), and the checks between them (docs/collisions.md):

* ``vehicle: {radius: 0.1}`` (:class:`VehicleConfig`): the vehicles' radius rho, m; two agents
  closer than 2 rho have collided.
* ``safety: {radius: d_s, gain: k, damping: c, max_accel: cap, avoid_target: true}`` (:class:`SafetyConfig`):
  the repulsive term added to the control (21); absent (the default) means no avoidance.
* ``controller.l``: a number (the ring radius, m) or ``{slot_spacing: d}`` (:class:`SlotSpacing`),
  the radius that puts neighbouring slots d metres apart along the ring, l = N d / (2 pi), N the
  number of agents on the ring (leader included: slot angles are theta0 + 2 pi i / N, i = 0..M,
  see :mod:`ti_encircle.problem.build`).

:class:`~ti_encircle.config.ScenarioConfig` holds ``vehicle`` (optional: absent, the radius is
0.1 m and no proximity is measured), ``safety`` (optional) and ``controller.l: RingRadius``;
:func:`resolve_ring` turns ``{slot_spacing: d}`` into the radius once the follower count is known,
and :func:`collision_warnings` / :func:`check_collision_config` are the cross checks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Literal, Optional, Union

from pydantic import Discriminator, Tag

from ...core.messages import number
from ...config.fields import NonNegFloat, PosFloat, StrictModel
from ..plant_mismatch.config import PlantRConfig
from ..state_noise.config import StateNoiseConfig

__all__ = ["VehicleConfig", "SafetyConfig", "SlotSpacing", "RingRadius", "CollisionSections",
           "ring_radius", "slot_gap", "interaction_radius", "check_collision_config", "resolve_ring",
           "collision_errors", "ProximitySpec", "proximity_spec",
           "sections_of", "collision_warnings", "proximity_enabled", "measures_proximity", "DEFAULT_RADIUS"]

#: ``vehicle.radius`` where the scenario has no ``vehicle`` section, m.
DEFAULT_RADIUS = 0.1


class VehicleConfig(StrictModel):
    """``vehicle``: the size of every agent (and of the target, where it is an obstacle)."""

    radius: PosFloat = DEFAULT_RADIUS  # m: a small quadrotor
    #: u_max, m/s^2: the input the plant (1) gets is saturated in norm, |u_i| <= u_max, for
    #: every law (features/saturation, docs/laws.md); absent: no saturation. A section that sets
    #: only this key does not measure proximity (:func:`measures_proximity`).
    max_accel: Optional[PosFloat] = None
    #: each agent's true r around model.r (features/plant_mismatch, docs/laws.md, "Mismatch in
    #: r"); absent: every plant runs with model.r. Like max_accel, it measures no proximity.
    r: Optional[PlantRConfig] = None
    #: each agent measures its own p, v, a with Gaussian noise and its law acts on the
    #: measurement (features/state_noise, docs/laws.md, "Noise on the own state"); absent: the
    #: laws read the true state. Like max_accel, it measures no proximity.
    state_noise: Optional[StateNoiseConfig] = None


class SafetyConfig(StrictModel):
    """``safety``: the repulsion added to the control (21) (docs/collisions.md, "Avoidance").

    Each agent within ``radius`` (d_s, m) pushes with k (1 - d / d_s)^2 (m/s^2, ``gain`` = k)
    and damps the pair's relative velocity along their line with c (1 - d / d_s) (``damping`` =
    c, 1/s, default 0); an agent's summed push is capped at ``max_accel`` (m/s^2, default
    ``gain``) in norm. ``avoid_target``: whether the target repels too. ``hold_integral``: the
    integral of the sliding surface (20) is held while the agent is pushed (default true).
    """

    method: Optional[Literal["potential"]] = None  # absent: potential (``cbf``: .cbf_config)
    radius: PosFloat
    gain: PosFloat
    damping: NonNegFloat = 0.0
    hold_integral: bool = True
    max_accel: Optional[PosFloat] = None
    avoid_target: bool = True

    @property
    def cap(self) -> float:
        """The bound on the norm of an agent's repulsion, m/s^2."""
        return float(self.gain if self.max_accel is None else self.max_accel)


class SlotSpacing(StrictModel):
    """``controller.l: {slot_spacing: d}``: neighbouring slots d metres apart along the ring."""

    slot_spacing: PosFloat


def _ring_form(v) -> Optional[str]:
    if isinstance(v, Mapping) or isinstance(v, SlotSpacing):
        return "~spacing"
    if isinstance(v, (int, float, str)) and not isinstance(v, bool):
        return "~radius"
    return None


#: The type of ``controller.l``: a radius (m) or ``{slot_spacing: d}``.
RingRadius = Annotated[
    Union[Annotated[PosFloat, Tag("~radius")], Annotated[SlotSpacing, Tag("~spacing")]],
    Discriminator(_ring_form, custom_error_type="bad_form",
                  custom_error_message="expected a ring radius in m (a number > 0) or "
                                       "{slot_spacing: d} (neighbouring slots d m apart)"),
]


@dataclass(frozen=True)
class CollisionSections:
    """The validated ``vehicle``, ``safety`` (None: no avoidance) and ``controller.l``."""

    vehicle: VehicleConfig
    safety: Optional[SafetyConfig]
    l: Union[float, SlotSpacing]


def ring_radius(l, n_agents: int) -> float:
    """The ring radius l, m, of a ``controller.l`` value.

    Parameters
    ----------
    l : float or SlotSpacing
        A radius (m), returned as is, or ``{slot_spacing: d}``: l = N d / (2 pi), so that
        neighbouring slots are d apart along the ring (their straight-line distance is
        :func:`slot_gap`, slightly less).
    n_agents : int
        N, agents on the ring: the leader and the M followers.
    """
    if isinstance(l, SlotSpacing):
        return int(n_agents) * float(l.slot_spacing) / (2.0 * math.pi)
    if isinstance(l, Mapping):
        return int(n_agents) * float(l["slot_spacing"]) / (2.0 * math.pi)
    return float(l)


def resolve_ring(controller, n_agents: int) -> None:
    """Turn ``controller.l: {slot_spacing: d}`` into its radius N d / (2 pi), in place, keeping d
    (``controller.slot_spacing``); a radius is left as it is."""
    if isinstance(controller.l, SlotSpacing):
        d = float(controller.l.slot_spacing)
        from ...config.fields import set_validated

        set_validated(controller, "l", ring_radius(controller.l, n_agents))
        controller._slot_spacing = d


def collision_errors(sec: Mapping, n_agents: int) -> list[str]:
    """The cross-check errors of ``vehicle``, ``safety`` and ``controller.l`` among the sections
    that passed the schema (``sec``, by name), for N agents."""
    ctl = sec.get("controller")
    if ctl is None:
        return []
    sections = CollisionSections(vehicle=sec.get("vehicle") or VehicleConfig(),
                                 safety=sec.get("safety"), l=ctl.l)
    model = sec.get("model")
    errs = check_collision_config(sections, n_agents, r=float(model.r) if model else 5.6956,
                                  sigma_min=0.0)[0]
    integ = sec.get("integration")
    refuse = getattr(sections.safety, "scheme_errors", None)  # the safety filter's (method: cbf)
    if refuse is not None and integ is not None:
        errs += refuse(str(integ.scheme))
    return errs


def slot_gap(l_m: float, n_agents: int) -> float:
    """Straight-line distance between neighbouring slots, 2 l sin(pi / N), m (inf for N = 1).

    With l from ``{slot_spacing: d}`` it is d sin(pi / N) / (pi / N): 0.64 d for N = 2, 0.83 d for
    N = 3, above 0.95 d from N = 6 on.
    """
    n = int(n_agents)
    return math.inf if n < 2 else 2.0 * float(l_m) * math.sin(math.pi / n)


def interaction_radius(vehicle: VehicleConfig, safety: Optional[SafetyConfig]) -> float:
    """The grid's search radius, m: max(2 vehicle.radius, safety.radius) (the cell size, up to
    :data:`.grid.CELL_MARGIN`)."""
    r = 2.0 * float(vehicle.radius)
    if safety is None:
        return r
    # the safety filter (method: cbf) senses its neighbours within its sensing radius
    return max(r, float(safety.radius), float(getattr(safety, "sense", 0.0)))


def check_collision_config(sections: CollisionSections, n_agents: int, *, r: float,
                           sigma_min: float) -> tuple[list[str], list[str]]:
    """The cross-field checks of the three sections: (errors, warnings), ``"yaml.path: ..."``.

    Parameters
    ----------
    n_agents : int
        N, leader included.
    r : float
        The actuator constant of (1), 1/s (``model.r``).
    sigma_min : float
        The smallest sliding gain sigma_i of (21) (``controller.sigma``).

    Returns
    -------
    errors : list of str
        ``safety.radius`` not above two vehicle radii (the push would begin only at contact).
    warnings : list of str
        Slots closer than two vehicle radii and slots inside the target's safety disk
        (:mod:`.feasibility`); slots closer than d_s (neighbours on their slots still
        repel); every sigma_i above r times the repulsion's bound (the sliding mode then cancels
        the repulsion on the sliding surface: docs/collisions.md).
    """
    errs: list[str] = []
    warns: list[str] = []
    rho = float(sections.vehicle.radius)
    l_m = ring_radius(sections.l, n_agents)
    gap = slot_gap(l_m, n_agents)
    from .feasibility import ring_warnings, slot_gap_warnings  # docs/collisions.md, issue 26

    warns += slot_gap_warnings(l_m, n_agents, rho, gap)
    warns += ring_warnings(l_m, n_agents, rho, sections.safety)
    s = sections.safety
    if s is not None:
        if s.radius <= 2.0 * rho:
            errs.append(
                f"safety.radius: {number(s.radius)} m is not above two vehicle radii (2 x "
                f"vehicle.radius = {number(2.0 * rho)} m), so the repulsion would begin only "
                f"after contact; give safety.radius > {number(2.0 * rho)}, e.g. "
                f"{number(4.0 * rho)}")
        if gap < s.radius:
            warns.append(
                f"safety.radius: {number(s.radius)} m exceeds the gap between neighbouring slots "
                f"({number(gap)} m, l = {number(l_m)} m, N = {n_agents}): agents on their slots "
                f"still repel each other, so the formation is never reached exactly (the sliding "
                f"mode and the repulsion fight there); use safety.radius <= {number(gap)} or "
                f"controller.l: {{slot_spacing: {number(1.05 * s.radius)}}} or more")
        errs.extend(getattr(s, "own_errors", list)())  # the safety filter's (method: cbf)
        if sigma_min > r * s.cap and getattr(s, "method", None) != "cbf":
            warns.append(
                f"controller.sigma: {number(sigma_min)} exceeds r x the repulsion's bound "
                f"({number(r)} x {number(s.cap)} = {number(r * s.cap)}): once an agent is on its "
                f"sliding surface (20) the control (21) cancels the repulsion, which then acts "
                f"only while the surface is being reached (docs/collisions.md); to avoid "
                f"collisions throughout, raise safety.max_accel (or safety.gain) above "
                f"{number(sigma_min / r)} m/s^2")
    return errs, warns


@dataclass(frozen=True)
class ProximitySpec:
    """The numbers a backend measures proximity and avoids with (``Problem.proximity``).

    Attributes
    ----------
    search_radius : float
        m, :func:`interaction_radius`.
    collision_distance : float
        ``2 vehicle.radius``, m.
    safety_radius, gain, max_accel, damping : float
        d_s (m), k and the cap (m/s^2), c (1/s) of the push; all 0 without ``safety``.
    include_target : bool
        Whether the target is an obstacle (``safety.avoid_target``; True without ``safety``).
    avoid : bool
        Whether the push enters the control (21): a ``safety`` section is given.
    hold_integral : bool
        Whether the integral of (20) is held while an agent is pushed (``safety.hold_integral``).
    """

    search_radius: float
    collision_distance: float
    safety_radius: float = 0.0
    gain: float = 0.0
    max_accel: float = 0.0
    include_target: bool = True
    avoid: bool = False
    damping: float = 0.0
    hold_integral: bool = False

    def kwargs(self) -> dict:
        """The keyword arguments of both backends' ``proximity`` functions."""
        return dict(search_radius=self.search_radius, collision_distance=self.collision_distance,
                    safety_radius=self.safety_radius, gain=self.gain, max_accel=self.max_accel,
                    include_target=self.include_target, damping=self.damping)


def proximity_spec(cfg) -> Optional[ProximitySpec]:
    """The :class:`ProximitySpec` of a validated scenario; None where it measures no proximity
    (no ``vehicle`` and no ``safety`` section: :func:`proximity_enabled`)."""
    if not proximity_enabled(cfg):
        return None
    vehicle = cfg.vehicle if cfg.vehicle is not None else VehicleConfig()
    s = cfg.safety
    base = dict(search_radius=interaction_radius(vehicle, s),
                collision_distance=2.0 * float(vehicle.radius))
    if s is None:
        return ProximitySpec(**base)
    if getattr(s, "method", None) == "cbf":  # the filter (.cbf_config): the grid, no push
        return ProximitySpec(**base, safety_radius=float(s.radius), max_accel=s.cap,
                             include_target=bool(s.avoid_target), avoid=True)
    return ProximitySpec(**base, safety_radius=float(s.radius), gain=float(s.gain),
                         max_accel=s.cap, include_target=bool(s.avoid_target), avoid=True,
                         damping=float(s.damping), hold_integral=bool(s.hold_integral))


def sections_of(cfg) -> CollisionSections:
    """The three sections of a validated scenario (``vehicle`` absent: the default radius).

    ``controller.l`` is the resolved radius (:func:`resolve_ring` has run), or, in a scenario
    whose follower count failed validation, the form given."""
    return CollisionSections(vehicle=cfg.vehicle if cfg.vehicle is not None else VehicleConfig(),
                             safety=cfg.safety, l=cfg.controller.l)


def measures_proximity(vehicle, safety) -> bool:
    """Whether ``vehicle`` and ``safety`` (validated sections or None) ask for proximity to be
    measured: a ``safety`` section, or a ``vehicle`` section that sets anything but
    ``max_accel``, ``r`` and ``state_noise`` (the saturation, the mismatch in r and the
    own-state noise alone measure nothing; ``vehicle: {}`` still measures)."""
    if safety is not None:
        return True
    if vehicle is None:
        return False
    given = set(vehicle.model_fields_set)
    return not given or bool(given - {"max_accel", "r", "state_noise"})


def proximity_enabled(cfg) -> bool:
    """Whether a run measures proximity every step: the scenario has a ``safety`` section or a
    ``vehicle`` section beyond ``max_accel`` (docs/collisions.md, "When proximity is
    measured"; :func:`measures_proximity`)."""
    return measures_proximity(cfg.vehicle, cfg.safety)


def collision_warnings(cfg) -> list[str]:
    """The warnings of :func:`check_collision_config` for a validated scenario (``validate``
    prints them, a run's ``summary.json`` lists them)."""
    sigma = cfg.controller.sigma
    sigma_min = float(min(sigma)) if isinstance(sigma, list) else float(sigma)
    return check_collision_config(sections_of(cfg), cfg.n_agents, r=float(cfg.model.r),
                                  sigma_min=sigma_min)[1]

