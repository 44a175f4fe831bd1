"""A run's figures: what :meth:`ti_encircle.results.single.SimulationResult.plot` draws, assembled from
the drawing functions of :mod:`~ti_encircle.plots.run` and ``scale`` and the features' figures
(:meth:`ti_encircle.features.base.Feature.figures`: the observer components, the rotating ring's
slot angles), each imported where it draws: this module loads no matplotlib."""

from __future__ import annotations

from ..features.registry import config_features
from .annotate import drawn_bound

__all__ = ["run_figures", "drawn_bound"]


def run_figures(res, snapshots=None, density: bool = False, columns: int = 2) -> dict:
    """The figures of a :class:`~ti_encircle.results.single.SimulationResult` (see its ``plot``)."""
    from . import run as plotting

    c = res.config.controller
    tol = res.config.metrics.settle_tol
    f = res.formation
    omega = float(getattr(c, "omega", 0.0))
    theta_end = c.theta0 + omega * float(res.t[-1]) if omega != 0.0 else c.theta0  # the ring drawn at t_final
    (t1, t1_note), (t2, t2_note) = drawn_bound(res, "T1_max"), drawn_bound(res, "T2_max")
    scheme = f"\n{res.scheme_label}"  # what the scheme is (issue 27)
    return {
        "trajectories": plotting.plot_trajectories(res.target, res.agents, c.l, theta_end,
                                                   columns=columns),
        "target_observer_errors": plotting.plot_observer_errors(
            res.t, res.target_obs_error, "Target observer (9): error norm per follower" + t1_note + scheme,
            tol=tol, bound=t1, columns=columns, components=res.target_obs_components),
        "leader_observer_errors": plotting.plot_observer_errors(
            res.t, res.leader_obs_error, "Leader observer (16): error norm per follower" + t2_note + scheme,
            tol=tol, bound=t2, columns=columns, components=res.leader_obs_components),
        "formation_errors": plotting.plot_formation_errors(
            res.t, f["distance_error"], f["slot_angle_error"], columns=columns),
        # the features the run has on, in registry order (observer components, rotation)
        **{name: draw() for feature in config_features(res.config)
           for name, draw in feature.figures(res, columns).items()},
        **_scale_figures(res, snapshots, density, columns),
    }


def _scale_figures(res, snapshots, density: bool, columns: int) -> dict:
    """``snapshots`` and ``density`` (:mod:`ti_encircle.plots.scale`), where asked for."""
    from . import scale as plotting_scale

    c = res.config.controller
    out = {}
    if snapshots is not None:
        out["snapshots"] = plotting_scale.plot_snapshots(res.t, res.target, res.agents, c.l, c.theta0,
                                                         snapshots, columns=columns)
    if density:
        out["density"] = plotting_scale.plot_density(res.target, res.agents, columns=columns)
    return out
