"""Configuration pieces of issue #12: ``target.input`` and ``controller.omega``, with their checks.

Standalone for now: the models here are what :mod:`ti_encircle.config` gains when they are wired
in (docs/maneuver.md, "How this plugs into the step"): ``TargetConfig.input:
Optional[TargetInput] = None`` and ``ControllerConfig.omega: Num = 0.0``. Until then
:class:`ManeuverTarget` and :class:`RotationConfig` carry them, and :func:`check_input` and
:func:`margin_warnings` give the errors and the ``validate`` warnings in the house style
(``"yaml.path: what is wrong; what to do"``).

YAML forms of ``target.input`` (exactly one key)::

    input: {constant: [ux, uy]}                                     # m/s^2
    input: {sinusoid: {amplitude: [ax, ay], omega: w, phase: [px, py]}}  # m/s^2, rad/s, rad
    input: {circle: {speed: V, radius: R, direction: ccw}}          # m/s, m; ccw or cw
    input: {piecewise: [{t: 0.0, u: [ux, uy]}, {t: 5.0, u: [...]}]}  # s, m/s^2; held, 0 before
"""

from __future__ import annotations

import re
from typing import Literal, Optional

import numpy as np
from pydantic import Field, ValidationError, model_validator

from .config import NonNegFloat, Num, PosFloat, StrictModel, Vec2, translate_errors
from .maneuver_margins import controller_margin, leader_observer_margin, target_observer_margin
from .messages import number
from .rotating_slots import feedforward_amplitude
from .target_input import InputEncoding, circle_drift_velocity, circle_initial_state, input_sup

__all__ = ["SinusoidInput", "CircleInput", "InputKnot", "TargetInput", "ManeuverTarget",
           "RotationConfig", "check_input", "margin_warnings", "circle_start_warning",
           "INPUT_KINDS"]

INPUT_KINDS = ("constant", "sinusoid", "circle", "piecewise")


class SinusoidInput(StrictModel):
    """``u_T,c(t) = amplitude_c sin(omega t + phase_c)``."""

    amplitude: Vec2  # m/s^2
    omega: PosFloat  # rad/s
    phase: Vec2 = [0.0, 0.0]  # rad


class CircleInput(StrictModel):
    """A constant turn at ``speed`` on a circle of ``radius``, from the target's p0 and heading
    (docs/maneuver.md, 1.3)."""

    speed: PosFloat  # m/s
    radius: PosFloat  # m
    direction: Literal["ccw", "cw"] = "ccw"


class InputKnot(StrictModel):
    """``u`` held from time ``t`` to the next knot."""

    t: NonNegFloat  # s
    u: Vec2  # m/s^2


class TargetInput(StrictModel):
    """The target's input u_T(t) of (2) with input: exactly one of the kinds."""

    constant: Optional[Vec2] = None
    sinusoid: Optional[SinusoidInput] = None
    circle: Optional[CircleInput] = None
    piecewise: Optional[list[InputKnot]] = Field(default=None, min_length=1)

    @model_validator(mode="after")
    def _exactly_one(self):
        if sum(getattr(self, k) is not None for k in INPUT_KINDS) != 1:
            raise ValueError("give exactly one of constant, sinusoid, circle, piecewise, e.g. "
                             "{sinusoid: {amplitude: [0.1, 0.1], omega: 0.5}}")
        return self

    @property
    def kind(self) -> str:
        return next(k for k in INPUT_KINDS if getattr(self, k) is not None)

    def spec(self) -> dict:
        """``{kind: body}`` as :func:`ti_encircle.target_input.encode_input` takes it."""
        return self.model_dump(mode="json", exclude_none=True)


class ManeuverTarget(StrictModel):
    """The ``target`` section with its input (what ``config.TargetConfig`` becomes)."""

    p0: Vec2 = [0.0, 0.0]
    v0: Vec2 = [0.0, 0.0]
    a0: Vec2 = [0.0, 0.0]
    input: Optional[TargetInput] = None

    def input_spec(self) -> dict | None:
        return None if self.input is None else self.input.spec()


class RotationConfig(StrictModel):
    """``controller.omega``: the slots turn at omega (rad/s; > 0 counter-clockwise), (18)-(19)."""

    omega: Num = 0.0


def check_input(target: dict, prefix: str = "target") -> list[str]:
    """Every problem of a raw ``target`` section's input, as ``"yaml.path: message"`` strings.

    Parameters
    ----------
    target : dict
        The raw ``target`` mapping (``p0``, ``v0``, ``a0``, ``input``).
    prefix : str
        The YAML path of that mapping.

    Returns
    -------
    list of str
        Empty when it is valid.
    """
    try:
        cfg = ManeuverTarget.model_validate(target)
    except ValidationError as exc:
        return [_vec2_wording(e) for e in translate_errors(exc, ManeuverTarget, prefix)]
    errs = []
    knots = cfg.input.piecewise if cfg.input is not None else None
    for k in range(1, len(knots or ())):
        if not knots[k].t > knots[k - 1].t:
            errs.append(f"{prefix}.input.piecewise[{k}].t: knot times must increase, got "
                        f"{number(knots[k].t)} after {number(knots[k - 1].t)}; list the knots in "
                        "time order, each time once")
    return errs


_VEC2_KEYS = ("constant", "amplitude", "phase", "u")
_ITEMS = re.compile(r"^(?P<path>\S+): expected 2 items, got (?P<n>\d+)$")


def _vec2_wording(msg: str) -> str:
    """config words a wrong-length 2-vector this way for p0/v0/a0 only (phase 2: add
    :data:`_VEC2_KEYS` to its list and drop this)."""
    if msg.endswith(".piecewise: expected 1 items, got 0"):
        return (msg[: -len("expected 1 items, got 0")] + "give at least one knot, e.g. "
                "[{t: 0.0, u: [0.1, 0.0]}]")
    m = _ITEMS.match(msg)
    if m and re.split(r"[.\[]", m["path"])[-1] in _VEC2_KEYS:
        n = int(m["n"])
        return f"{m['path']}: expected a 2-vector [x, y], got {n} value{'s' * (n != 1)}"
    return msg


def _fmt(x: float) -> str:
    return f"{x:.2g}"


def margin_warnings(enc: InputEncoding, r: float, beta, kappa, sigma, l: float, omega: float,
                    t_final: float | None = None) -> list[str]:
    """The ``validate`` warnings where the sign gains cannot dominate the input (margin < 1).

    Parameters
    ----------
    enc : InputEncoding
        The target input.
    r : float
        1/s.
    beta, kappa : array_like, shape (3, M)
        Sign gains of (9) and (16) over the levels p, v, a.
    sigma : array_like, shape (N,)
        Switching gains of (21).
    l, omega : float
        Radius (m) and rotation rate (rad/s).
    t_final : float, optional
        Horizon of the run, s: the input's sup is taken over it.

    Returns
    -------
    list of str
        One per dominated gain, naming the key, the two sides, the margin and what to change.
    """
    u_sup = input_sup(enc, t_final)
    ru = float(r) * float(np.max(np.abs(u_sup)))
    out = []
    m = target_observer_margin(beta, r, u_sup)
    if m < 1.0:
        b = float(np.min(np.atleast_2d(np.asarray(beta, float))[-1]))
        out.append(f"observers.target.beta: the gains cannot dominate the input: the a level's "
                   f"smallest gain {number(b)} < r sup|u_T| = {number(ru)} (target.input), margin "
                   f"{_fmt(m)}; the target observer (9) cannot follow the maneuvering target; "
                   f"raise beta's a level above {number(ru)} or use a smaller input")
    m = leader_observer_margin(kappa, r, u_sup, l, omega)
    if m < 1.0:
        k = float(np.min(np.atleast_2d(np.asarray(kappa, float))[-1]))
        ff = feedforward_amplitude(l, omega, r)
        load = ru + ff
        parts = []
        if ru > 0:
            parts.append(f"r sup|u_T| = {number(ru)}")
        if ff > 0:
            parts.append(f"the rotation's omega^2 l sqrt(omega^2 + r^2) = {number(ff)}")
        out.append(f"observers.leader.kappa: the gains cannot dominate the leader's input on its "
                   f"slot: the a level's smallest gain {number(k)} < {' + '.join(parts)}"
                   f"{' = ' + number(load) if len(parts) > 1 else ''}, margin {_fmt(m)}; the "
                   f"leader observer (16) will not settle; raise kappa's a level above "
                   f"{number(load)}" + (" or use a smaller controller.omega" if ff > 0 else ""))
    m = controller_margin(sigma, r, u_sup)
    if m < 1.0:
        out.append(f"controller.sigma: the switching gain cannot dominate the input: the smallest "
                   f"sigma {number(float(np.min(sigma)))} < r sup|u_T| = {number(ru)}, margin "
                   f"{_fmt(m)}; the sliding surfaces (20) cannot stay at zero and the formation "
                   f"follows with an error; raise controller.sigma above {number(ru)}")
    return out


def circle_start_warning(target: ManeuverTarget, r: float, tol: float = 1e-9) -> str | None:
    """A warning when a ``circle`` input starts off its circle (the circle then drifts).

    Returns
    -------
    str or None
    """
    c = target.input.circle if target.input is not None else None
    if c is None:
        return None
    drift = circle_drift_velocity(target.p0, target.v0, target.a0, c.speed, c.radius, r,
                                  c.direction)
    speed = float(np.hypot(*drift))
    if speed <= tol * max(1.0, c.speed):
        return None
    v0, a0 = circle_initial_state(target.p0, target.v0, c.speed, c.radius, c.direction)

    def show(v):  # rounding noise of the angles (1e-17) shown as 0
        scale = float(np.max(np.abs(v))) or 1.0
        return "[" + ", ".join(f"{x if abs(x) > 1e-12 * scale else 0.0:.6g}" for x in v) + "]"

    return (f"target.input.circle: the target does not start on its circle, so the circle's "
            f"centre drifts at {number(speed)} m/s ({show(drift)}); for a pure circle set "
            f"target.v0: {show(v0)} and target.a0: {show(a0)}")
