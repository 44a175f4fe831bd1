"""How far the sign gains dominate a maneuvering target's input (docs/maneuver.md, section 2).

With the target (2) driven by u_T, the input enters the target observer (9) at the acceleration
level only, as the common unknown term ``-r u_T`` of every follower's error; the observer stays
exact if and only if every follower's acceleration-level sign gain covers it:

    min_i beta_a,i >= r sup_t |u_T,c(t)|   for c = x, y

(strictly, for the fixed-time convergence from any initial error). The margin reported is
``beta_a,min / (r max_c sup|u_T,c|)``: above 1 the gains dominate. The leader observer (16) and
the sliding surfaces (20)-(21) see the same input once the leader is on its slot, the leader
observer also the rotation's feed-forward. Pure NumPy; no Taichi.
"""

from __future__ import annotations

import math

import numpy as np

from ..rotation.model import feedforward_amplitude
from ...core.theory import fixed_time_bound

__all__ = ["target_observer_margin", "leader_observer_margin", "controller_margin",
           "t1_max_forced"]


def _ratio(gain: float, load: float) -> float:
    return math.inf if load == 0.0 else gain / load


def _level_a_min(gains) -> float:
    g = np.asarray(gains, dtype=np.float64)
    if g.ndim == 2:  # (3, M) over the levels p, v, a
        g = g[2]
    return float(np.min(g))


def target_observer_margin(beta, r: float, u_sup) -> float:
    """``beta_a,min / (r max_c sup|u_T,c|)`` of the target observer (9); inf without input.

    Parameters
    ----------
    beta : array_like, shape (3, M), (M,) or scalar
        Sign gains of (9) over the levels p, v, a (only the a level counts).
    r : float
        1/s.
    u_sup : array_like, shape (2,)
        ``sup|u_T,c|`` per axis, m/s^2 (:func:`.model.input_sup`).

    Returns
    -------
    float
        > 1: the observer tracks the maneuvering target exactly after a fixed time; < 1: it
        cannot, at least while ``r |u_T,c(t)|`` exceeds the smallest gain.
    """
    return _ratio(_level_a_min(beta), float(r) * float(np.max(np.abs(u_sup))))


def leader_observer_margin(kappa, r: float, u_sup, l: float = 0.0, omega: float = 0.0) -> float:
    """Steady-state margin of the leader observer (16): ``kappa_a,min / sup r |u_0,c|``.

    On its slot the leader's input is ``u_0 = u_T + f`` (f the rotation's feed-forward), so
    ``r |u_0,c| <= r sup|u_T,c| + omega^2 l sqrt(omega^2 + r^2)``; the margin uses this bound
    (sufficient; the transient input before the leader settles is larger, as without input).

    Parameters
    ----------
    kappa : array_like, shape (3, M), (M,) or scalar
    r : float
    u_sup : array_like, shape (2,)
    l : float
        Radius, m.
    omega : float
        Rotation rate, rad/s.

    Returns
    -------
    float
    """
    load = float(r) * float(np.max(np.abs(u_sup))) + feedforward_amplitude(l, omega, r)
    return _ratio(_level_a_min(kappa), load)


def controller_margin(sigma, r: float, u_sup) -> float:
    """``sigma_min / (r max_c sup|u_T,c|)`` of the sliding surfaces (20)-(21).

    With the rotation's feed-forward in (21) every agent's reaching law is
    ``s' = -sigma sign(s) - r u_T`` once the leader and the observers have settled; below 1 the
    surfaces leave zero and the formation follows with a forced error instead of settling.

    Parameters
    ----------
    sigma : array_like, shape (N,) or scalar
    r : float
    u_sup : array_like, shape (2,)

    Returns
    -------
    float
    """
    return _ratio(float(np.min(sigma)), float(r) * float(np.max(np.abs(u_sup))))


def t1_max_forced(lambda_min_h: float, n_agents: int, alpha, beta, r: float, u_sup) -> float:
    """T1max (11) with the input: the a level's ``beta_min`` replaced by ``beta_a,min - r u_bar``.

    Parameters
    ----------
    lambda_min_h : float
    n_agents : int
        N, all agents (as printed, docs/model.md erratum 4).
    alpha, beta : array_like, shape (3, M)
    r : float
    u_sup : array_like, shape (2,)

    Returns
    -------
    float
        s; inf where the gains do not dominate (margin <= 1).
    """
    b = np.array(np.broadcast_to(np.asarray(beta, dtype=np.float64), (3, np.shape(alpha)[-1])))
    b[2] = b[2] - float(r) * float(np.max(np.abs(u_sup)))
    if np.min(b[2]) <= 0.0:
        return math.inf
    return fixed_time_bound(lambda_min_h, n_agents, alpha, b)
