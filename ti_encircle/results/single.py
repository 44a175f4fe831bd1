"""The result of one simulation: named arrays, metrics, ``save()`` and ``plot()``."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import ResultsFormatError
from . import metrics
from ..problem.bound_checks import bound_checks
from ..features.registry import config_features, config_warnings, result_warnings, summary_order
from ..backends.contract import RawRun, SolverStats
from .fields import OPTIONAL_ARRAYS, package_versions
from .control_metrics import control_metrics, law_of, max_accel
from .settling import diagnose_unsettled, formation_settling, settling_from_last_exceed


@dataclass
class SimulationResult:
    """One run's recorded trajectories and metrics.

    Arrays (R recorded samples, N = M + 1 agents, agent 0 the leader; columns x, y, vx, vy, ax, ay):

    ``t`` (R,) s; ``target`` (R, 6); ``agents`` (R, N, 6); ``u`` (R, N, 2) the control (21);
    ``s`` (R, N, 2) the sliding variable (20); ``target_obs_error`` (R, M) and
    ``leader_obs_error`` (R, M): per follower, the largest error norm of observer (9) / (16) over
    the p, v, a levels; ``final_state`` (N, 20) in the layout of :mod:`ti_encircle.problem.build`;
    ``target_obs_components``, ``leader_obs_components`` (R, M, 3, 2) with
    ``output.observer_components`` (else None).

    Attributes
    ----------
    config : ScenarioConfig
        The resolved configuration.
    topology : Topology
    stats : dict
        Per-step statistics from the backend (``last_exceed_target``, ``last_exceed_leader``,
        ``peak_abs_u``, ``substeps_total``, ``substeps_max``).
    t1_max, t2_max : float
        The fixed-time bounds (11) and (17), s.
    wall_time : dict
        ``compile_s`` and ``run_s``.
    """

    config: object
    topology: object
    n_steps: int
    dt: float
    t: np.ndarray
    target: np.ndarray
    agents: np.ndarray
    u: np.ndarray
    s: np.ndarray
    target_obs_error: np.ndarray
    leader_obs_error: np.ndarray
    final_state: np.ndarray
    final_target: np.ndarray
    stats: dict
    t1_max: float
    t2_max: float
    wall_time: dict = field(default_factory=dict)
    #: the scheme used and why (:class:`ti_encircle.problem.scheme_choice.SchemeChoice`)
    scheme_choice: object = None
    #: ``output.observer_components``: (R, M, 3, 2) per follower, level (p, v, a) and axis (x, y),
    #: phi - x_T of observer (9) and hat - x_0 of observer (16); None when not recorded
    target_obs_components: np.ndarray | None = None
    leader_obs_components: np.ndarray | None = None
    #: with proximity measured: (R,) the closest pair's distance per sample, m (inf: none
    #: within the search radius), and the pairs closer than two vehicle radii; else None
    min_distance: np.ndarray | None = None
    colliding_pairs: np.ndarray | None = None
    #: with ``controller.slots: {assign: bearing}``: (N,) every agent's slot index; None: agent
    #: i holds slot i
    slot_of: np.ndarray | None = None

    @classmethod
    def from_raw(cls, raw: RawRun, member: int = 0, **fields) -> SimulationResult:
        """The result of member ``member`` of a backend's :class:`RawRun`; ``fields`` are the
        other attributes (``config``, ``topology``, ``n_steps``, ``dt``, ``t1_max``, ...)."""
        return cls(**raw.member(member), **fields)

    def __repr__(self) -> str:
        st = self.settling_time
        integ = self.config.integration
        fmt = lambda v: "never" if v is None else f"{v:.4g} s"  # noqa: E731
        return (f"<SimulationResult: {self.n_followers} followers + leader, {self.topology.kind}, "
                f"{self.scheme} on {integ.backend}, dt={integ.dt:g} s, {len(self.t)} samples to "
                f"t={self.t[-1]:g} s; settled: target observer {fmt(st['target_observer'])}, leader "
                f"observer {fmt(st['leader_observer'])}>")

    @classmethod
    def load(cls, run_dir: str | os.PathLike) -> "SimulationResult":
        """A run folder written by :meth:`save` loaded back (see :func:`.load.load`)."""
        from .store import read_run

        def make(kind, fields):
            if kind != "single":
                raise ResultsFormatError(f"{run_dir}: holds an ensemble; load it with ti_encircle.load")
            return cls(**fields)

        return read_run(run_dir, make)

    def to_dataframe(self, quantities=None):
        """Long-form table (t, agent, quantity, value); see :func:`.tables.to_dataframe`."""
        from .tables import to_dataframe

        return to_dataframe(self, quantities)

    def to_xarray(self):
        """``xarray.Dataset`` (time x agent x component); see :func:`.tables.to_xarray`."""
        from .tables import to_xarray

        return to_xarray(self)

    def animate(self, **kwargs):
        """An HTML5/JS animation for notebooks; see :func:`ti_encircle.plots.animation.html_animation`."""
        from ..plots.animation import html_animation

        return html_animation(self, **kwargs)

    @property
    def n_agents(self) -> int:
        """N, leader included."""
        return self.agents.shape[1]

    @property
    def n_followers(self) -> int:
        """M."""
        return self.agents.shape[1] - 1

    @cached_property
    def formation(self) -> dict[str, np.ndarray]:
        """Time series of the formation errors (see :func:`.metrics.formation_errors`).

        After a dropout a dropped follower's errors are NaN from its dropout on (it is no longer
        part of the formation), and with ``reassign`` the others are measured against their new
        slots."""
        c = self.config.controller
        omega = getattr(c, "omega", 0.0)
        f = metrics.formation_errors(self.target, self.agents, c.l, c.theta0, omega, self.t,
                                     self._slot_offsets())
        flying = self._flying()
        if flying is None:
            return f
        active, offsets = flying  # (R, N) each
        turn = omega * np.asarray(self.t, np.float64)[:, None]
        f["slot_angle_error"] = metrics.wrap_to_pi(f["angle"] - (c.theta0 + offsets) - turn)
        for k in ("distance_error", "slot_angle_error", "velocity_error", "acceleration_error"):
            f[k] = np.where(active, f[k], np.nan)
        return f

    @property
    def min_dwell(self) -> float:
        """How long an error must stay below its tolerance before t_final to count as settled, s."""
        return self.config.metrics.dwell(self.n_steps * self.dt)

    @cached_property
    def settling_time(self) -> dict[str, float | None]:
        """Settling times (s; None: not settled for :attr:`min_dwell` before t_final).

        ``target_observer`` and ``leader_observer`` exact to the step; ``formation`` (distance and
        slot angle errors both within ``metrics.formation_*_tol``) to the record interval.
        """
        st = self.stats
        mt = self.config.metrics
        dwell = self.min_dwell
        return {
            "target_observer": settling_from_last_exceed(st["last_exceed_target"], self.n_steps, self.dt, dwell),
            "leader_observer": settling_from_last_exceed(st["last_exceed_leader"], self.n_steps, self.dt, dwell),
            "formation": formation_settling(self.t, self.formation, mt.formation_distance_tol,
                                            mt.formation_angle_tol_deg, dwell),
        }

    @property
    def scheme(self) -> str:
        """The scheme the run used, ``explicit`` or ``implicit`` (``integration.scheme: auto`` resolved)."""
        return self.scheme_choice.scheme if self.scheme_choice is not None else self.config.integration.scheme

    @property
    def scheme_label(self) -> str:
        """What the scheme is, as figures' titles name it: ``explicit Euler, dt = 0.001 s``,
        ``continuous-time limit (implicit, dt = 0.001 s)``, ``sampled exchange at T_s = ...``."""
        from ..problem.scheme_choice import scheme_label

        label = self.scheme_choice.label if self.scheme_choice is not None else ""
        return label or scheme_label(self.scheme, self.config)

    @property
    def warnings(self) -> list[str]:
        """Warnings about the run's numerics (an explicit run near its chattering band, implicit
        steps stopped at ``implicit_max_sweeps``) and the features' (:meth:`Feature.config_warnings
        <ti_encircle.features.base.Feature.config_warnings>`: the vehicles' spacing,
        docs/collisions.md)."""
        from ..problem.scheme_choice import solver_warnings

        numerics = list(self.scheme_choice.warnings) if self.scheme_choice is not None else []
        integ = self.config.integration
        numerics += solver_warnings(self.stats, float(integ.implicit_tol),  # issue 28
                                    int(integ.implicit_max_sweeps))
        return (numerics + config_warnings(self.config) + result_warnings(self)
                + self._close_approach_warning())

    def _close_approach_warning(self) -> list[str]:
        """A close approach in a run that measured no proximity (no ``vehicle`` section): two
        agents nearer than two default vehicle radii at a recorded sample."""
        from ..features.proximity.config import DEFAULT_RADIUS

        if getattr(self.config, "vehicle", None) is not None or self.agents.ndim != 3:
            return []
        dmin, k, (i, j) = self.closest_approach
        if not dmin < 2 * DEFAULT_RADIUS:
            return []
        return [f"agents {i} and {j} came within {dmin:.3g} m of each other at t = {self.t[k]:.4g} s, "
                f"closer than two radii of a small quadrotor (2 x {DEFAULT_RADIUS:g} m); the run "
                "models point agents: add a vehicle section (vehicle.radius) to count collisions at "
                "every step, and a safety section to avoid them"]

    @cached_property
    def closest_approach(self) -> tuple[float, int, tuple[int, int]]:
        """``(distance (m), sample index, (i, j))`` of the closest two agents over the recorded
        samples (:func:`.metrics.min_inter_agent_distance`)."""
        return metrics.min_inter_agent_distance(self.agents)

    @cached_property
    def summary(self) -> dict:
        """Everything ``summary.json`` holds (JSON-able)."""
        topo = self.topology
        dmin, k_min, pair = self.closest_approach
        from .fields import FORMAT_VERSION

        return {
            "format_version": FORMAT_VERSION,  # of the saved files, checked by ti_encircle.load
            "n_followers": self.n_followers,
            "n_agents": self.n_agents,
            "backend": self.config.integration.backend,
            "scheme": self.scheme,
            **({"scheme_choice": self.scheme_choice.to_dict()} if self.scheme_choice is not None else {}),
            "warnings": self.warnings,
            # the registered features the run has on (ti_encircle.features.registry)
            "features": [f.name for f in config_features(self.config)],
            "topology": {
                "kind": topo.kind,
                "n_edges": int(topo.n_edges),
                "max_degree": int(topo.max_degree),
                "pinned": [int(p) for p in topo.pinned],
            },
            "lambda_min_H": float(topo.lambda_min_h),
            "lambda_max_H": float(topo.lambda_max_h),
            "T1_max": float(self.t1_max),
            "T2_max": float(self.t2_max),
            # whether each bound's hypotheses hold on this run (ti_encircle.problem.bound_checks)
            "bounds": bound_checks(self.config, float(topo.lambda_min_h), self.t1_max, self.t2_max,
                                   self.u[:, 0, :]),
            "bounds_note": ("T1_max (11) and T2_max (17) as printed, with N = all agents (docs/model.md "
                            "erratum 4); a bound whose hypotheses fail on the run is kept as a number "
                            "and flagged in bounds.<name>.applies / reason"),
            "settle_tol": float(self.config.metrics.settle_tol),
            "min_dwell": float(self.min_dwell),
            "formation_tol": {"distance_m": float(self.config.metrics.formation_distance_tol),
                              "angle_deg": float(self.config.metrics.formation_angle_tol_deg)},
            "settling_time": self.settling_time,
            "unsettled": diagnose_unsettled(self),
            "final": self._final_metrics(),
            # the observers' largest error at t_final (m): explicit Euler's chattering band shows here
            "final_observer_error": {
                "target_observer": float(np.max(self.target_obs_error[-1])) if self.target_obs_error.size else 0.0,
                "leader_observer": float(np.max(self.leader_obs_error[-1])) if self.leader_obs_error.size else 0.0,
            },
            "final_time": float(self.t[-1]),
            "min_inter_agent_distance": float(dmin),
            "min_inter_agent_distance_at": {
                "t": float(self.t[k_min]),
                "agents": [int(pair[0]), int(pair[1])],
            },
            "peak_abs_u": float(self.stats["peak_abs_u"]),
            # issue 30: peak |u|, total variation, time saturated, success (results/control_metrics)
            "control": control_metrics(self.t, self.u, max_accel(self.config),
                                       self.settling_time["formation"], law_of(self.config)),
            "substeps": {"total": int(self.stats["substeps_total"]), "max": int(self.stats["substeps_max"])},
            **self._implicit_summary(),
            **({"controller_l": float(self.config.controller.l)}  # controller.l was a slot spacing
               if self.config.controller.slot_spacing is not None else {}),
            **self._slots_summary(),  # controller.slots: bearing (issue 26)
            # the features' entries (collisions: issue #11, communication: issue 13)
            **{k: v for f in summary_order() for k, v in (f.summary(self) or {}).items()},
            "n_steps": int(self.n_steps),
            "wall_time": {k: float(v) for k, v in self.wall_time.items()},
            "config": self.config.to_dict(),
            "versions": package_versions(),
        }

    def _final_metrics(self) -> dict:
        """``final`` of the summary: the errors (5) at t_final over the agents still flying; after
        a dropout ``dropped_followers`` lists the ones left out (their errors say nothing of the
        formation)."""
        c = self.config.controller
        args = (c.l, c.theta0, getattr(c, "omega", 0.0), float(self.t[-1]))
        flying = self._flying(at_end=True)
        if flying is None or flying[0].all():
            return metrics.final_metrics(self.target, self.agents, *args,
                                         offsets=self._slot_offsets())
        active, offsets = flying
        fin = metrics.final_metrics(self.target, self.agents[:, active], *args, offsets=offsets[active])
        fin["dropped_followers"] = [int(i) for i in np.flatnonzero(~active)]
        return fin

    def _slots_summary(self) -> dict:
        """``{"slots": ...}`` (:func:`ti_encircle.problem.slots.slots_summary`) under
        ``controller.slots: {assign: bearing}``; else empty."""
        if self.slot_of is None:
            return {}
        from ..problem.slots import slots_summary

        return {"slots": slots_summary(self.slot_of)}

    def _slot_offsets(self):
        """Every agent's slot relative to the leader's, rad, (N,), under ``controller.slots:
        {assign: bearing}`` (:attr:`slot_of`); None: agent i's slot is slot i."""
        if self.slot_of is None:
            return None
        from ..problem.slots import slot_offsets

        return slot_offsets(self.slot_of, self.n_agents)

    def _flying(self, at_end: bool = False):
        """The agents still part of the formation (:meth:`ti_encircle.features.base.Feature.flying`,
        the first feature on that removes some: dropout); None: every agent throughout."""
        for f in config_features(self.config):
            flying = f.flying(self, at_end)
            if flying is not None:
                return flying
        return None

    def _implicit_summary(self) -> dict:
        """Sweep statistics of the implicit scheme's observer solve (empty for explicit runs)."""
        sv = SolverStats.from_stats(self.stats)
        if sv is None:  # the explicit scheme
            return {}
        integ = self.config.integration
        out = {
            # the NumPy reference has its own solver (Jacobi or coloured Gauss-Seidel sweeps)
            "solver": integ.implicit_solver if integ.backend == "taichi" else "numpy_reference",
            "sweeps_mean": sv.sweeps_total / max(1, self.n_steps),
            "sweeps_max": int(sv.sweeps_max),
            "unconverged_steps": int(sv.unconverged_steps),
            "unconverged_max_change": float(sv.unconverged_max_change),
            "tol": float(self.config.integration.implicit_tol),
        }
        nt = sv.newton
        if nt is not None:  # the Taichi engine's solver (the NumPy reference has its own)
            out.update({
                "newton_steps_mean": nt.newton_total / max(1, self.n_steps),
                "cg_iterations_mean": nt.cg_total / max(1, self.n_steps),
                "cg_iterations_max": int(nt.cg_max),
                "omega_final": float(nt.omega_final),
                "omega_cuts": int(nt.omega_cuts),
            })
        return {"implicit": out}

    def arrays(self) -> dict[str, np.ndarray]:
        """The named arrays written to ``timeseries.npz``."""
        return {
            "t": self.t,
            "target": self.target,
            "agents": self.agents,
            "u": self.u,
            "s": self.s,
            "target_obs_error": self.target_obs_error,
            "leader_obs_error": self.leader_obs_error,
            "final_state": self.final_state,
            "final_target": self.final_target,
            **{k: getattr(self, k) for k in OPTIONAL_ARRAYS if getattr(self, k) is not None},
        }

    def plot(self, snapshots=None, density: bool = False, columns: int = 2) -> dict:
        """The four figures (matplotlib ``Figure`` objects) keyed by :data:`FIGURE_NAMES`.

        trajectories (the paper's Fig. 2), target_observer_errors (Fig. 3),
        leader_observer_errors (Fig. 4) and formation_errors (distance and slot-angle errors);
        the observer figures have one panel per level (m, m/s, m/s^2) where the components were
        recorded, else one panel of the largest level's norm, labelled as such;
        with ``output.observer_components`` also target_observer_components and
        leader_observer_components (Figs. 3-4 per level and axis, :mod:`ti_encircle.features.observer_components.figures`).
        ``snapshots`` (times in s) adds ``snapshots``, every agent at those times, and
        ``density=True`` adds ``density``, where the followers went
        (:mod:`ti_encircle.plots.scale`). ``columns=1`` sizes every figure for one column
        of a two-column paper (3.5 in wide; default 2, the full 7.16 in width). With
        ``controller.omega != 0`` the trajectories draw the ring's slots at t_final and
        ``slot_angles`` shows every agent's angle about the target against its turning slot.
        """
        from ..plots.result_figures import run_figures

        return run_figures(self, snapshots, density, columns)

    def save(self, out_dir: str | os.PathLike, figures: bool = True, formats=("png",),
             dpi: float | None = None) -> dict[str, Path]:
        """Write ``timeseries.npz``, ``summary.json`` and (optionally) the PNG figures.

        ``timeseries.npz`` holds :meth:`arrays` and the backend statistics (``stats.<name>``), so
        :meth:`load` gives the run back.

        All or nothing: the formats, dpi and folder are checked first, every file is written to
        a temporary name, and only when the last is complete are they moved into place (an
        error, a full disk, leaves the folder as it was). The folder is locked meanwhile
        (:mod:`.locks`). A non-finite metric is written as ``null``, with a warning.
        ``formats`` and ``dpi``: of the figures (:func:`ti_encircle.plots.run.save_figures`).
        Returns the written paths by name (a figure by its stem for PNG, by its file name for
        the other formats).
        """
        from .run_output import save_run

        return save_run(self, out_dir, figures, formats, dpi)
