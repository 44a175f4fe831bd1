"""The collisions over time of a run that measures proximity (docs/collisions.md, "Collisions over
time"): the closest pair's distance per sample with two vehicle radii (a contact) marked, and
the number of pairs in contact beneath it.

Drawn from a result's ``min_distance`` and ``colliding_pairs`` (each (R,)). The grid finds pairs
only within the search radius s = max(2 vehicle.radius, safety.radius); a sample with no pair that
close (``inf``) is drawn as a mark on the top edge, labelled ``> s``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ...plots.style import BOUND_COLOUR, PALETTE, TOL_COLOUR, figsize, label, styled

__all__ = ["plot_collisions_over_time", "collision_figures"]


@styled
def plot_collisions_over_time(t, min_distance, colliding_pairs, collision_distance: float,
                              search_radius: float, safety_radius: float = 0.0,
                              columns: int = 2) -> Figure:
    """The closest approach and the pairs in contact over time.

    Parameters
    ----------
    t : array_like, shape (R,)
        Sample times, s.
    min_distance : array_like, shape (R,)
        The closest pair's distance at each sample, m (agents, and the target where it is an
        obstacle); inf where no pair is within ``search_radius``.
    colliding_pairs : array_like, shape (R,)
        Pairs closer than ``collision_distance`` at each sample.
    collision_distance : float
        Two vehicle radii, m: a contact.
    search_radius : float
        m, the grid's search radius (the largest distance the record can show).
    safety_radius : float
        d_s, m (``safety.radius``; 0: no avoidance, not drawn).
    columns : {1, 2}
        Width of a one- or two-column paper figure.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes sharing the time axis: the distance (top) and the pairs in contact (bottom).
    """
    t = np.asarray(t, dtype=np.float64)
    d = np.asarray(min_distance, dtype=np.float64)
    n = np.asarray(colliding_pairs, dtype=np.float64)
    if d.shape != t.shape or n.shape != t.shape:
        raise ValueError(f"min_distance {d.shape} and colliding_pairs {n.shape} must have the "
                         f"shape of t {t.shape}")
    fig = Figure(figsize=figsize(columns, 0.75), layout="constrained")
    ax, bx = fig.subplots(2, 1, sharex=True, height_ratios=(2.0, 1.0))
    finite = np.isfinite(d)
    top = 1.05 * float(search_radius)
    ax.plot(t, np.where(finite, d, np.nan), color=PALETTE[5], lw=1.0, label="closest pair")
    if (~finite).any():
        ax.plot(t[~finite], np.full(int((~finite).sum()), top), ls="none", marker="|",
                color=BOUND_COLOUR, ms=4, label=f"none within {search_radius:.3g} m")
    ax.axhline(collision_distance, color=PALETTE[6], lw=1.0, ls="--",
               label=f"contact, 2 radius = {collision_distance:.3g} m")
    if safety_radius > 0.0:
        ax.axhline(safety_radius, color=TOL_COLOUR, lw=0.8, ls=":",
                   label=f"safety radius {safety_radius:.3g} m")
    low = float(np.nanmin(d[finite])) if finite.any() else collision_distance
    ax.set_ylim(min(0.0, low), 1.12 * float(search_radius))
    ax.set_ylabel(label(r"\min_{i<j}\,d_{ij}", "m"))
    ax.legend(loc="best", fontsize="small")
    worst = f"closest {low:.3g} m" if finite.any() else f"no pair within {search_radius:.3g} m"
    ax.set_title(f"Closest approach over time ({worst}; {int((n > 0).sum())} of {t.size} "
                 "samples in contact)")
    bx.step(t, n, where="post", color=PALETTE[6], lw=1.0)
    bx.set_ylim(bottom=0.0, top=max(1.0, float(np.max(n)) * 1.1) if n.size else 1.0)
    bx.set_ylabel("pairs in\ncontact")
    bx.set_xlabel(label("t", "s"))
    return fig


def collision_figures(res, name: str, columns: int = 2) -> dict:
    """``{name: draw}`` where ``res`` (a :class:`~ti_encircle.results.single.SimulationResult`)
    recorded the collisions over time, else ``{}``; ``draw()`` draws
    :func:`plot_collisions_over_time` with the run's own vehicle radius and search radius."""
    if getattr(res, "min_distance", None) is None or getattr(res, "colliding_pairs", None) is None:
        return {}
    from functools import partial

    from .config import proximity_spec

    spec = proximity_spec(res.config)
    if spec is None:
        return {}
    return {name: partial(plot_collisions_over_time, res.t, res.min_distance, res.colliding_pairs,
                          spec.collision_distance, spec.search_radius, spec.safety_radius,
                          columns=columns)}
