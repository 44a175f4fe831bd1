"""The rotating ring's figure: every agent's angle about the target against time, beside its
turning slot ``theta0 + 2 pi i / N + omega t`` (docs/maneuver.md, 3.1).

Headless like :mod:`ti_encircle.plots.run` (``matplotlib.figure.Figure``, no pyplot).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .model import slot_angles_at
from ...plots.style import LEADER_COLOUR, figsize, follower_colour, label, styled

__all__ = ["plot_slot_angles", "rotation_figures"]


@styled
def plot_slot_angles(t, target, agents, theta0: float, omega: float, max_lines: int = 10,
                     columns: int = 2, slot_of=None) -> Figure:
    """Agents' angles about the target (solid) and their slots (dashed) against time, deg.

    The measured angle ``atan2(p_i - p_T)`` is unwrapped along time and shifted by whole turns
    to end nearest its slot, so a ring that turns draws straight lines of slope omega.

    Parameters
    ----------
    t : array_like, shape (T,)
        s.
    target : array_like, shape (T, 6)
    agents : array_like, shape (T, N, 6)
        Row 0 the leader.
    theta0 : float
        The leader's slot angle at t = 0, rad.
    omega : float
        ``controller.omega``, rad/s.
    max_lines : int
        At most this many agents are drawn (the leader and followers chosen evenly).
    columns : {1, 2}
    slot_of : array_like of int, shape (N,), optional
        Agent i's slot (``controller.slots: {assign: bearing}``); default slot i.

    Returns
    -------
    matplotlib.figure.Figure
        One axes.
    """
    t = np.asarray(t, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    agents = np.asarray(agents, dtype=np.float64)
    n = agents.shape[1]
    rel = agents[:, :, 0:2] - target[:, None, 0:2]
    ang = np.unwrap(np.arctan2(rel[..., 1], rel[..., 0]), axis=0)
    slots = slot_angles_at(theta0, n, omega, t)  # (T, N)
    if slot_of is not None:  # agent i against its own slot
        slots = slots[:, np.asarray(slot_of, dtype=np.int64)]
    ang += 2 * np.pi * np.round((slots[-1] - ang[-1]) / (2 * np.pi))
    rows = np.unique(np.linspace(0, n - 1, min(n, max_lines)).round().astype(int))
    fig = Figure(figsize=figsize(columns, 0.6), layout="constrained")
    ax = fig.subplots()
    for i in rows:
        c = LEADER_COLOUR if i == 0 else follower_colour(i - 1)
        name = "leader" if i == 0 else f"follower {i}"
        ax.plot(t, np.degrees(ang[:, i]), color=c, lw=1.2, label=name)
        ax.plot(t, np.degrees(slots[:, i]), color=c, lw=0.8, ls="--")
    ax.set_xlabel(label("t", "s"))
    ax.set_ylabel(label("angle about the target", "deg"))
    ax.set_title(f"Rotating ring, omega = {omega:g} rad/s: angles (solid) and slots (dashed)")
    ax.legend(loc="best", fontsize="small", ncols=2)
    return fig


def rotation_figures(res, name: str = "slot_angles", columns: int = 2) -> dict:
    """``{name: draw}``, ``draw()`` drawing :func:`plot_slot_angles` of a
    :class:`~ti_encircle.results.single.SimulationResult`, for ``controller.omega != 0``; else
    ``{}``."""
    from functools import partial

    omega = float(getattr(res.config.controller, "omega", 0.0))
    if omega == 0.0:
        return {}
    return {name: partial(plot_slot_angles, res.t, res.target, res.agents,
                          res.config.controller.theta0, omega, columns=columns,
                          slot_of=getattr(res, "slot_of", None))}
