"""``target.input`` and ``controller.omega``: their models, cross checks and warnings (issue #12).

:class:`TargetInput` is ``TargetConfig.input`` (None: the paper's unforced target (2));
``ControllerConfig.omega`` (rad/s, default 0) turns the slots (docs/maneuver.md, section 3).
:func:`knot_errors` is the cross check of a piecewise input; :func:`maneuver_warnings` gives the
``validate``/``summary.json`` warnings where the sign gains cannot dominate the input
(:func:`margin_warnings`) or a circle does not start on its circle (:func:`circle_start_warning`),
in the house style (``"yaml.path: what is wrong; what to do"``).

YAML forms of ``target.input`` (exactly one key)::

    input: {constant: [ux, uy]}                                     # m/s^2
    input: {sinusoid: {amplitude: [ax, ay], omega: w, phase: [px, py]}}  # m/s^2, rad/s, rad
    input: {circle: {speed: V, radius: R, direction: ccw}}          # m/s, m; ccw or cw
    input: {piecewise: [{t: 0.0, u: [ux, uy]}, {t: 5.0, u: [...]}]}  # s, m/s^2; held, 0 before
"""

from __future__ import annotations

from typing import Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from ...core.messages import number
from .margins import controller_margin, leader_observer_margin, target_observer_margin
from ..rotation.model import feedforward_amplitude
from .model import (InputEncoding, circle_drift_velocity, circle_initial_state, encode_input,
                    input_sup)
from ...config.fields import NonNegFloat, Num, PosFloat, StrictModel, Vec2

__all__ = ["SinusoidInput", "CircleInput", "InputKnot", "TargetInput", "knot_errors",
           "input_encoding", "maneuver_warnings", "margin_warnings", "circle_start_warning",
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
        """``{kind: body}`` as :func:`.model.encode_input` takes it."""
        return self.model_dump(mode="json", exclude_none=True)


def knot_errors(target, prefix: str = "target") -> list[str]:
    """The cross check of a piecewise input: knot times increase.

    Parameters
    ----------
    target : TargetConfig
        The validated ``target`` section.
    prefix : str
        Its YAML path.

    Returns
    -------
    list of str
        ``"target.input.piecewise[k].t: ..."``; empty when valid.
    """
    knots = target.input.piecewise if target.input is not None else None
    errs = []
    for k in range(1, len(knots or ())):
        if not knots[k].t > knots[k - 1].t:
            errs.append(f"{prefix}.input.piecewise[{k}].t: knot times must increase, got "
                        f"{number(knots[k].t)} after {number(knots[k - 1].t)}; list the knots in "
                        "time order, each time once")
    return errs


def input_encoding(cfg) -> InputEncoding:
    """The array encoding of a configuration's ``target.input``.

    KIND_NONE without one, and also for an input that is identically zero (a constant or
    sinusoid of zero size, a piecewise table of zero values): u_T = 0 is the paper's target (2),
    stepped as it always was (the forced target's exact step would round differently).
    """
    t = cfg.target
    enc = encode_input(None if t.input is None else t.input.spec(), float(cfg.model.r),
                       t.p0, t.v0)
    if not np.any(input_sup(enc)):
        return encode_input(None, float(cfg.model.r))
    return enc


def maneuver_warnings(cfg, gains: dict) -> list[str]:
    """The warnings of ``target.input`` and ``controller.omega`` for a configuration.

    Parameters
    ----------
    cfg : ScenarioConfig
    gains : dict
        ``beta``, ``kappa`` (3, M) as :func:`ti_encircle.core.gains.observer_gains` resolves them.

    Returns
    -------
    list of str
        :func:`margin_warnings` (over the run's horizon) and :func:`circle_start_warning`;
        empty without an input and rotation.
    """
    omega = float(cfg.controller.omega)
    if cfg.target.input is None and omega == 0.0:
        return []
    n = cfg.followers.count + 1
    sigma = np.broadcast_to(np.asarray(cfg.controller.sigma, dtype=np.float64), (n,))
    out = margin_warnings(input_encoding(cfg), float(cfg.model.r), gains["beta"], gains["kappa"],
                          sigma, float(cfg.controller.l), omega, float(cfg.integration.t_final))
    circle = circle_start_warning(cfg.target, float(cfg.model.r))
    return out + ([circle] if circle else [])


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


def circle_start_warning(target, r: float, tol: float = 1e-9) -> str | None:
    """A warning when a ``circle`` input starts off its circle (the circle then drifts).

    Parameters
    ----------
    target : TargetConfig
    r : float
        1/s.
    tol : float
        Drift speeds below ``tol * max(1, V)`` count as none.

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
