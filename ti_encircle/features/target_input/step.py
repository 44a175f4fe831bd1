"""One exact step of the forced target: the state at ``t + h`` from the state at ``t``.

The target with input (docs/maneuver.md, section 1) is linear, so a step of any length has a
closed form. Per axis, with ``phi1(x) = 1 - e^(-x)`` and ``phi2(x) = x - 1 + e^(-x)``, a constant
input u held for h takes ``(p, v, a)`` to::

    p + v h + u h^2 / 2 + (a - u) phi2(r h) / r^2,   v + u h + (a - u) phi1(r h) / r,
    u + (a - u) e^(-r h)

A harmonic input ``bias + amp sin(w t + phase)`` is the bias held constant plus the sine's
bounded particular solution ``x_s(t)`` (the a level ``Im(amp G e^(i(w t + phase)))``,
``G = r / (r + i w)``, the v and p levels that divided by ``i w`` and ``(i w)^2``): the step
moves ``x - x_s(t)`` under the bias and adds ``x_s(t + h)``. A piecewise input is held between
knots; a knot strictly inside ``(t, t + h)`` splits the step there. The backends advance the
target this way when it has an input (the kernels by their own ``ti.func``, the reference by
:func:`advance_target`), so the recorded target is the exact solution to rounding.
"""

from __future__ import annotations

import math

import numpy as np

from .model import AMP, BIAS, KIND_HARMONIC, KIND_PIECEWISE, OMEGA, PHASE, InputEncoding

__all__ = ["phi12", "hold_step", "sine_particular", "advance_target"]

#: Below this r h the phi functions are summed as series (their closed forms cancel).
SERIES_BELOW = 0.1


def phi12(x: float) -> tuple[float, float]:
    """``(1 - e^(-x), x - 1 + e^(-x))`` for x >= 0, to rounding (series below 0.1, 12 terms)."""
    if x < SERIES_BELOW:
        p1 = p2 = 0.0
        term = 1.0
        for k in range(1, 13):
            term *= x / k  # x^k / k!
            sgn = 1.0 if k % 2 else -1.0
            p1 += sgn * term
            if k >= 2:
                p2 -= sgn * term
        return p1, p2
    p1 = 1.0 - math.exp(-x)
    return p1, x - p1


def hold_step(x: np.ndarray, u: np.ndarray, r: float, h: float) -> np.ndarray:
    """The state (6,) after ``h`` s of the constant input ``u`` (2,) from ``x`` (6,), exactly."""
    p1, p2 = phi12(r * h)
    da = x[4:6] - u
    out = np.empty(6)
    out[0:2] = x[0:2] + x[2:4] * h + u * (h * h / 2) + da * (p2 / (r * r))
    out[2:4] = x[2:4] + u * h + da * (p1 / r)
    out[4:6] = u + da * (1.0 - p1)
    return out


def sine_particular(coef: np.ndarray, r: float, t: float) -> np.ndarray:
    """The bounded particular solution (6,) of the sine part of a harmonic input at t (0 when
    its frequency is 0: that sine is a constant, part of the bias)."""
    w = coef[OMEGA]
    out = np.zeros(6)
    if w == 0.0:
        return out
    g = r / (r + 1j * w)
    for ax in range(2):
        e = coef[AMP + ax] * g * np.exp(1j * (w * t + coef[PHASE + ax]))
        out[4 + ax] = e.imag
        out[2 + ax] = -e.real / w
        out[ax] = -e.imag / (w * w)
    return out


def advance_target(enc: InputEncoding, r: float, x, t: float, h: float) -> np.ndarray:
    """The target's state at ``t + h`` from ``x`` at t under the input, exactly (module docstring).

    Parameters
    ----------
    enc : InputEncoding
        Harmonic or piecewise (the unforced target is stepped by the schemes themselves).
    r : float
        1/s.
    x : array_like, shape (6,)
        ``(p, v, a)`` at t (m, m/s, m/s^2).
    t, h : float
        s; h >= 0.

    Returns
    -------
    ndarray, shape (6,)
    """
    x = np.asarray(x, dtype=np.float64)
    if enc.kind == KIND_HARMONIC:
        c = enc.coef
        bias = c[BIAS:BIAS + 2].copy()
        if c[OMEGA] == 0.0:
            bias += c[AMP:AMP + 2] * np.sin(c[PHASE:PHASE + 2])
        return hold_step(x - sine_particular(c, r, t), bias, r, h) + sine_particular(c, r, t + h)
    if enc.kind != KIND_PIECEWISE:
        raise ValueError("advance_target needs a harmonic or piecewise input")
    knots = enc.knots
    end = t + h
    tau = t
    for tk in knots[:, 0]:
        if t < tk < end:  # a knot inside the step: hold the input up to it
            x = hold_step(x, _held(knots, tau), r, tk - tau)
            tau = tk
    return hold_step(x, _held(knots, tau), r, end - tau)


def _held(knots: np.ndarray, t: float) -> np.ndarray:
    """The piecewise input at t: the last knot with ``t_k <= t`` (0 before the first)."""
    u = np.zeros(2)
    for row in knots:
        if t >= row[0]:
            u = row[1:3].copy()
    return u
