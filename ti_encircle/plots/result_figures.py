"""A run's figures: what :meth:`ti_encircle.results.single.SimulationResult.plot` draws, assembled from
the drawing functions of :mod:`~ti_encircle.plots.run`, ``components``, ``scale`` and
``maneuver`` (imported where they draw: this module loads no matplotlib)."""

from __future__ import annotations

from ..results.fields import COMPONENT_FIGURE_NAMES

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
    return {
        "trajectories": plotting.plot_trajectories(res.target, res.agents, c.l, theta_end,
                                                   columns=columns),
        "target_observer_errors": plotting.plot_observer_errors(
            res.t, res.target_obs_error, "Target observer (9): error norm per follower" + t1_note,
            tol=tol, bound=t1, columns=columns, components=res.target_obs_components),
        "leader_observer_errors": plotting.plot_observer_errors(
            res.t, res.leader_obs_error, "Leader observer (16): error norm per follower" + t2_note,
            tol=tol, bound=t2, columns=columns, components=res.leader_obs_components),
        "formation_errors": plotting.plot_formation_errors(
            res.t, f["distance_error"], f["slot_angle_error"], columns=columns),
        **_component_figures(res, columns),
        **_scale_figures(res, snapshots, density, columns),
        **_rotation_figure(res, omega, columns),
    }


def drawn_bound(res, key: str) -> tuple[float | None, str]:
    """A bound as a figure draws it: (value, "") where it applies; (None, a title note saying
    that it does not and why, in short) where its hypotheses fail (issue 28)."""
    b = res.summary["bounds"][key]
    if b["applies"]:
        return b["value"], ""
    name = "T1max (11)" if key == "T1_max" else "T2max (17)"
    if b.get("input_margin") is not None and b["input_margin"] <= 1.0 and "sign gain" in b["reason"]:
        sym = "beta" if key == "T1_max" else "kappa"
        gain = "$\\" + sym + "_{a,\\min}$"
        short = (f"{gain} = {b[sym + '_a_min']:.3g} <= r sup|{b['input']}| = "
                 f"{b['r_sup_input']:.3g}")
    else:
        short = b["reason"].split(": ")[1]
    return None, f"\n{name} = {b['value']:.3g} s not drawn: it does not apply ({short})"


def _rotation_figure(res, omega: float, columns: int) -> dict:
    """``slot_angles`` (:func:`ti_encircle.features.rotation.figures.plot_slot_angles`) for omega != 0."""
    if omega == 0.0:
        return {}
    from ..features.rotation.figures import plot_slot_angles

    return {"slot_angles": plot_slot_angles(res.t, res.target, res.agents,
                                            res.config.controller.theta0, omega,
                                            columns=columns)}


def _component_figures(res, columns: int) -> dict:
    """The error components of both observers (:data:`COMPONENT_FIGURE_NAMES`), where recorded."""
    from ..features.observer_components.figures import plot_observer_components

    out = {}
    for name, arr, title, sym, bound in (
            (COMPONENT_FIGURE_NAMES[0], res.target_obs_components,
             "Target observer (9): error components per follower", r"\phi - x_T",
             drawn_bound(res, "T1_max")[0]),
            (COMPONENT_FIGURE_NAMES[1], res.leader_obs_components,
             "Leader observer (16): error components per follower", r"\hat{x} - x_0",
             drawn_bound(res, "T2_max")[0])):
        if arr is not None:
            out[name] = plot_observer_components(res.t, arr, title, sym, bound=bound, columns=columns)
    return out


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
