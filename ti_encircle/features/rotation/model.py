"""Rotating encirclement: slots at ``theta_i(t) = theta0 + 2 pi i / N + omega t``.

The leader's offset from the target (18) turns at ``omega`` (rad/s, ``controller.omega``); the
followers' slots (19) are that offset rotated by the constant ``2 pi i / N``, so they turn with it
(docs/maneuver.md, section 3). This module gives the offset and its derivatives, which enter the
leader's errors (18) and the feed-forward of the control (21), and the slot angles for metrics and
figures. Pure NumPy; no Taichi.

With ``J = [[0, -1], [1, 0]]`` (a quarter turn) and ``d(t) = l (cos(theta0 + omega t),
sin(theta0 + omega t))``::

    d' = omega J d,   d'' = -omega^2 d,   d''' = -omega^3 J d

and the feed-forward that the input u of (1) must add to follow ``d`` exactly,
``f = (d''' + r d'') / r = -(omega^2 / r) (omega J + r I) d``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["slot_angles_at", "leader_offset_derivatives", "rotation_feedforward",
           "feedforward_amplitude", "wrap_angle"]


def wrap_angle(x):
    """Angles wrapped to ``[-pi, pi)``, rad (any shape)."""
    return (np.asarray(x, dtype=np.float64) + math.pi) % (2 * math.pi) - math.pi


def slot_angles_at(theta0: float, n_agents: int, omega: float, t) -> np.ndarray:
    """Slot angles ``theta0 + 2 pi i / N + omega t`` of agents i = 0..N-1 at times t, rad.

    Not wrapped (continuous in t, for plots of the ring turning); ``omega = 0`` gives
    :func:`ti_encircle.core.theory.slot_angles` at every t.

    Parameters
    ----------
    theta0 : float
        Leader angle at t = 0, rad.
    n_agents : int
        N.
    omega : float
        rad/s.
    t : array_like, shape (T,)
        s.

    Returns
    -------
    ndarray, shape (T, N)
    """
    t = np.asarray(t, dtype=np.float64)
    base = float(theta0) + 2.0 * math.pi * np.arange(n_agents, dtype=np.float64) / n_agents
    return base + float(omega) * t[..., None]


def leader_offset_derivatives(l: float, theta0: float, omega: float, t) -> np.ndarray:
    """The leader's slot offset ``d(t)`` from the target and its first three derivatives.

    Parameters
    ----------
    l : float
        Radius, m.
    theta0 : float
        rad.
    omega : float
        rad/s.
    t : array_like, shape (T,)
        s.

    Returns
    -------
    ndarray, shape (T, 4, 2)
        ``[d, d', d'', d''']`` in m, m/s, m/s^2, m/s^3. (18) with rotation reads
        ``e_p0 = p_0 - p_T - d``, ``e_v0 = v_0 - v_T - d'``, ``e_a0 = a_0 - a_T - d''``.
    """
    t = np.asarray(t, dtype=np.float64)
    th = float(theta0) + float(omega) * t
    c, s = np.cos(th), np.sin(th)
    w = float(omega)
    out = np.empty(t.shape + (4, 2))
    out[..., 0, 0], out[..., 0, 1] = l * c, l * s
    out[..., 1, 0], out[..., 1, 1] = -l * w * s, l * w * c
    out[..., 2, 0], out[..., 2, 1] = -l * w**2 * c, -l * w**2 * s
    out[..., 3, 0], out[..., 3, 1] = l * w**3 * s, -l * w**3 * c
    return out


def rotation_feedforward(offset, omega: float, r: float) -> np.ndarray:
    """Feed-forward ``f = -(omega^2 / r) (omega J + r I) d`` of a slot offset ``d``, m/s^2.

    The leader applies it to its exact offset ``d(t)``; follower i to its estimated one,
    ``R_i (p_hat_i - phi_p,i)`` (docs/maneuver.md, 3.4). ``omega = 0`` gives exactly 0.

    Parameters
    ----------
    offset : array_like, shape (..., 2)
        m.
    omega : float
        rad/s.
    r : float
        1/s.

    Returns
    -------
    ndarray, shape (..., 2)
    """
    d = np.asarray(offset, dtype=np.float64)
    w = float(omega)
    jd = np.stack([-d[..., 1], d[..., 0]], axis=-1)
    return -(w * w / r) * (w * jd + r * d)


def feedforward_amplitude(l: float, omega: float, r: float) -> float:
    """``r |f| = omega^2 l sqrt(omega^2 + r^2)``: what the rotation adds to ``r u`` of the leader
    in steady state (the largest value of each coordinate), m/s^3 (the units of ``r u``)."""
    return float(omega) ** 2 * float(l) * math.sqrt(float(omega) ** 2 + float(r) ** 2)
