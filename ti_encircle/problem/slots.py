"""Which follower takes which slot of the ring (``controller.slots``, docs/collisions.md).

The ring has N = M + 1 slots, slot k at the angle ``theta0 + 2 pi k / N`` about the target
((18)-(19), erratum 5 of docs/model.md); slot 0 is the leader's. ``assign: index`` (the default,
the paper) gives follower i slot i. ``assign: bearing`` gives the followers the slots in the order
of their bearing about the target at t = 0, measured from the leader's slot: follower i's bearing
is ``beta_i = (atan2(p_i - p_T) - theta0) mod 2 pi`` in [0, 2 pi), the followers sorted by
``(beta_i, i)`` (ties by index) take slots 1, 2, ..., M in that order, so that their order around
the ring is the order they start in and no two of their paths to the slots need to cross.

:func:`slot_order` computes the assignment of one start, :func:`bearing_slots` that of every
member of a problem from the member's own start, and :func:`slot_rotation` the rotations of (19)
it gives (:func:`ti_encircle.problem.build.apply_slots` writes them into ``params``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ASSIGNMENTS", "slot_order", "bearing_slots", "slot_rotation", "slot_offsets"]

#: The values of ``controller.slots.assign``.
ASSIGNMENTS = ("index", "bearing")
#: ``summary.json`` lists the permutation up to this many agents (beyond: ``timeseries.npz``).
SUMMARY_MAX_AGENTS = 10_000


def slot_order(positions, target, theta0: float) -> np.ndarray:
    """The slot of every agent under ``assign: bearing``.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        The agents' positions at t = 0, m; row 0 the leader.
    target : array_like, shape (>= 2,)
        The target's position at t = 0, m (columns 0, 1).
    theta0 : float
        The leader's slot angle about the target, rad (18).

    Returns
    -------
    ndarray of int64, shape (N,)
        ``slot_of[i]``: agent i's slot (0 for the leader; a permutation of 1..M for the followers):
        the followers in increasing ``((atan2(p_i - p_T) - theta0) mod 2 pi, i)`` take slots
        1..M. An agent exactly on the target has bearing ``-theta0 mod 2 pi`` (atan2(0, 0) = 0).
    """
    p = np.asarray(positions, dtype=np.float64)
    tg = np.asarray(target, dtype=np.float64)
    n = p.shape[0]
    rel = p[1:, :2] - tg[None, :2]
    beta = np.mod(np.arctan2(rel[:, 1], rel[:, 0]) - float(theta0), 2.0 * math.pi)
    order = np.lexsort((np.arange(n - 1), beta))  # by bearing, then by index
    slot_of = np.zeros(n, dtype=np.int64)
    slot_of[1 + order] = np.arange(1, n, dtype=np.int64)
    return slot_of


def slot_offsets(slot_of, n_agents: int) -> np.ndarray:
    """Each agent's slot relative to the leader's, rad: ``2 pi slot_of[i] / N`` (the ``offsets``
    of :func:`ti_encircle.results.metrics.formation_errors`), shape of ``slot_of``."""
    return 2 * math.pi * np.asarray(slot_of, dtype=np.float64) / int(n_agents)


def bearing_slots(state0, target0, theta0: float) -> np.ndarray:
    """:func:`slot_order` of every member, each from its own start.

    Parameters
    ----------
    state0 : ndarray, shape (B, N, >= 2)
        The members' initial states (positions in columns 0, 1, m).
    target0 : ndarray, shape (B, >= 2)
        The members' initial target states, m.
    theta0 : float
        The leader's slot angle, rad.

    Returns
    -------
    ndarray of int64, shape (B, N)
    """
    return np.stack([slot_order(state0[b, :, 0:2], target0[b], theta0)
                     for b in range(state0.shape[0])])


def slot_rotation(slot_of, n_agents: int) -> tuple[np.ndarray, np.ndarray]:
    """The rotations of (19) of an assignment: ``(cos, sin)`` of ``2 pi slot_of / N``, computed as
    the index assignment's ``2 pi i / N`` (so that ``slot_of = i`` gives the same bits)."""
    ang = 2 * math.pi * np.asarray(slot_of) / int(n_agents)
    return np.cos(ang), np.sin(ang)


def slots_summary(slot_of) -> dict:
    """The ``slots`` block of ``summary.json`` for one run (or member) under ``assign: bearing``.

    Parameters
    ----------
    slot_of : array_like of int, shape (N,)
        Agent i's slot (0 the leader's).

    Returns
    -------
    dict
        ``assign`` (``"bearing"``); ``array`` (``"timeseries.npz: slot_of"``, where the whole
        permutation always is); up to :data:`SUMMARY_MAX_AGENTS` agents also ``slot_of`` (N,):
        agent i's slot k, at the angle ``theta0 + 2 pi k / N`` about the target, and
        ``agent_in_slot`` (N,): the agent holding slot k (the inverse permutation).
    """
    s = np.asarray(slot_of, dtype=np.int64)
    out = {"assign": "bearing", "array": "timeseries.npz: slot_of"}
    if s.size > SUMMARY_MAX_AGENTS:
        return out
    inv = np.empty_like(s)
    inv[s] = np.arange(s.size)
    return {**out, "slot_of": [int(v) for v in s], "agent_in_slot": [int(v) for v in inv]}
