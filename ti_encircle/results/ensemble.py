"""Batched ensembles: B members that share the graph and gains, advanced together in one kernel.

``ensemble: {size: B, seed: S, perturb: {observer_error: [lo, hi], follower_offset: R}}`` in a
scenario makes :func:`ti_encircle.simulate` build B members from the scenario's initial state:

- ``observer_error``: every member's observers start at the truth plus an offset of magnitude
  ``E_b`` (drawn log-uniformly in [lo, hi] m, once per member) in a uniformly drawn direction,
  per follower, level and observer; this replaces ``observers.init``;
- ``follower_offset``: every follower's initial position moves by a vector drawn uniformly in a
  disk of radius R (m), per member.

The fused kernel's outermost loop runs over members in parallel (each member's time loop serial),
so the batch costs one launch per chunk of steps. Results are batch-first, ``(B, ...)``. The
members' problem is drawn by :func:`ti_encircle.problem.batch.batch_problem`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from . import metrics
from ..problem.bound_checks import bound_checks, bound_text
from ..features.base import REPORT_PLACES
from ..features.registry import config_features, report_order, result_warnings, summary_order
from ..problem.build import Problem
from ..problem.scheme_choice import solver_warnings
from .fields import package_versions
from .control_metrics import aggregate_control, control_metrics, law_of, max_accel
from .settling import formation_settling, settling_from_last_exceed

#: Quantiles of the settling times reported in the summary.
QUANTILES = (0.05, 0.5, 0.95)


def _stats_summary(values: list[float | None]) -> dict:
    """mean, max and quantiles over the members that settled; how many did."""
    ok = np.array([v for v in values if v is not None], dtype=np.float64)
    out = {"settled_fraction": float(len(ok) / len(values)) if values else 0.0}
    if ok.size:
        out.update(mean=float(ok.mean()), max=float(ok.max()), min=float(ok.min()),
                   **{f"q{int(q * 100):02d}": float(np.quantile(ok, q)) for q in QUANTILES})
    return out


@dataclass
class EnsembleResult:
    """The members of one ensemble run, batch-first.

    Arrays: ``t`` (R,); ``target`` (B, R, 6); ``agents`` (B, R, N, 6); ``u``, ``s`` (B, R, N, 2);
    ``target_obs_error``, ``leader_obs_error`` (B, R, M); ``final_state`` (B, N, 20). ``stats``
    holds per-member arrays (B,) of the backend statistics.
    """

    config: object
    topology: object
    problem: Problem
    t: np.ndarray
    target: np.ndarray
    agents: np.ndarray
    u: np.ndarray
    s: np.ndarray
    target_obs_error: np.ndarray
    leader_obs_error: np.ndarray
    final_state: np.ndarray
    stats: dict
    t1_max: float
    t2_max: float
    wall_time: dict
    scheme_choice: object = None
    #: ``output.observer_components``: (B, R, M, 3, 2) each, as :class:`SimulationResult`'s; else None
    target_obs_components: np.ndarray | None = None
    leader_obs_components: np.ndarray | None = None
    #: with proximity measured: (B, R) the closest pair's distance per sample, m (inf: none
    #: within the search radius), and the pairs closer than two vehicle radii; else None
    min_distance: np.ndarray | None = None
    colliding_pairs: np.ndarray | None = None
    #: with ``controller.slots: {assign: bearing}``: (B, N) every agent's slot index; None: agent
    #: i holds slot i
    slot_of: np.ndarray | None = None

    @property
    def size(self) -> int:
        """B, the number of members."""
        return self.agents.shape[0]

    def member_settling(self, which: str) -> list[float | None]:
        """Settling time (s) of every member for ``which`` = "target_observer" or "leader_observer"."""
        key = "last_exceed_target" if which == "target_observer" else "last_exceed_leader"
        dwell = self.config.metrics.dwell(self.problem.n_steps * self.problem.dt)
        return [settling_from_last_exceed(int(v), self.problem.n_steps, self.problem.dt, dwell)
                for v in self.stats[key]]

    def member_final(self) -> list[dict]:
        """:func:`.metrics.final_metrics` of every member."""
        c = self.config.controller
        omega, t_end = float(getattr(c, "omega", 0.0)), float(self.t[-1])  # rotating slots
        offs = [None] * self.size
        if self.slot_of is not None:  # controller.slots: bearing, each member's own slots
            from ..problem.slots import slot_offsets

            offs = [slot_offsets(self.slot_of[b], self.agents.shape[2]) for b in range(self.size)]
        return [metrics.final_metrics(self.target[b], self.agents[b], c.l, c.theta0, omega, t_end,
                                      offsets=offs[b])
                for b in range(self.size)]

    def member_control(self, b: int) -> dict:
        """:func:`.control_metrics.control_metrics` of member b (its formation's settling time
        against its own slots: the ``control`` block of its summary)."""
        c, mt = self.config.controller, self.config.metrics
        offs = None
        if self.slot_of is not None:
            from ..problem.slots import slot_offsets

            offs = slot_offsets(self.slot_of[b], self.agents.shape[2])
        f = metrics.formation_errors(self.target[b], self.agents[b], c.l, c.theta0,
                                     float(getattr(c, "omega", 0.0)), self.t, offs)
        settled = formation_settling(self.t, f, mt.formation_distance_tol,
                                     mt.formation_angle_tol_deg,
                                     mt.dwell(self.problem.n_steps * self.problem.dt))
        return control_metrics(self.t, self.u[b], max_accel(self.config), settled,
                               law_of(self.config))

    @property
    def scheme(self) -> str:
        """The scheme the members used, ``explicit`` or ``implicit`` (``auto`` resolved)."""
        return self.scheme_choice.scheme if self.scheme_choice is not None else self.config.integration.scheme

    @property
    def scheme_label(self) -> str:
        """What the scheme is, as figures' titles name it: ``explicit Euler, dt = 0.001 s``,
        ``continuous-time limit (implicit, dt = 0.001 s)``, ``sampled exchange at T_s = ...``."""
        from ..problem.scheme_choice import scheme_label

        label = self.scheme_choice.label if self.scheme_choice is not None else ""
        return label or scheme_label(self.scheme, self.config)

    def __repr__(self) -> str:
        st = self.summary["settling_time"]
        med = {k: (f"{v['q50']:.4g} s" if "q50" in v else "none") for k, v in st.items()}
        return (f"<EnsembleResult: {self.size} members x {self.agents.shape[2] - 1} followers, "
                f"{self.topology.kind}, {self.scheme}, {len(self.t)} samples to "
                f"t={self.t[-1]:g} s; median settling: target observer {med['target_observer']}, "
                f"leader observer {med['leader_observer']}; converged {self.summary['fraction_converged']:.0%}>")

    def to_dataframe(self, quantities=None):
        """Long-form table of the members' swarm quantities (t, member, quantity, value); see
        :func:`.tables.ensemble_dataframe`."""
        from .tables import ensemble_dataframe

        return ensemble_dataframe(self, quantities)

    def animate(self, member: int = 0, **kwargs):
        """An HTML5/JS animation of one member; see :func:`ti_encircle.plots.animation.html_animation`."""
        from ..plots.animation import html_animation

        return html_animation(self, member=member, **kwargs)

    @cached_property
    def summary(self) -> dict:
        """Per-member metrics and their aggregates (JSON-able)."""
        fin = self.member_final()
        st_t = self.member_settling("target_observer")
        st_l = self.member_settling("leader_observer")
        dist = [f["distance_error_max"] for f in fin]
        members = [{"settling_time": {"target_observer": a, "leader_observer": b},
                    "final": f, "peak_abs_u": float(self.stats["peak_abs_u"][i]),
                    "control": self.member_control(i)}  # issue 30
                   for i, (a, b, f) in enumerate(zip(st_t, st_l, fin))]
        if self.slot_of is not None:  # controller.slots: bearing, each member's own (issue 26)
            from ..problem.slots import slots_summary

            for i, m in enumerate(members):
                m["slots"] = slots_summary(self.slot_of[i])
        if "observer_error" in self.problem.extra:
            for i, e in enumerate(self.problem.extra["observer_error"]):
                members[i]["initial_observer_error"] = float(e)
        converged = [a is not None and b is not None for a, b in zip(st_t, st_l)]
        from .fields import FORMAT_VERSION

        features = summary_order()
        for f in features:  # the features' entries per member (collisions: issue #11)
            for i, m in enumerate(members):
                m.update(f.member_summary(self, i) or {})

        return {
            "format_version": FORMAT_VERSION,  # of the saved files, checked by ti_encircle.load
            "ensemble_size": self.size,
            "n_followers": self.agents.shape[2] - 1,
            "lambda_min_H": float(self.topology.lambda_min_h),
            "lambda_max_H": float(self.topology.lambda_max_h),
            "T1_max": float(self.t1_max),
            "T2_max": float(self.t2_max),
            # whether each bound's hypotheses hold (sup|u_0| over every member; ti_encircle.problem.bound_checks)
            "bounds": bound_checks(self.config, float(self.topology.lambda_min_h), self.t1_max,
                                   self.t2_max, self.u[:, :, 0, :]),
            "settle_tol": float(self.config.metrics.settle_tol),
            "features": [f.name for f in config_features(self.config)],
            "min_dwell": float(self.config.metrics.dwell(self.problem.n_steps * self.problem.dt)),
            **({"scheme": self.scheme_choice.scheme, "scheme_choice": self.scheme_choice.to_dict(),
                "warnings": list(self.scheme_choice.warnings) + solver_warnings(  # issue 28
                    self.stats, float(self.config.integration.implicit_tol),
                    int(self.config.integration.implicit_max_sweeps))
                + result_warnings(self)}  # the members' starts (issue 26)
               if self.scheme_choice is not None else {}),
            "settling_time": {"target_observer": _stats_summary(st_t), "leader_observer": _stats_summary(st_l)},
            "fraction_converged": float(np.mean(converged)),
            # issue 30: the members' control blocks, aggregated (each member's is in members)
            "control": aggregate_control([m["control"] for m in members]),
            "worst_final_distance_error": float(max(dist)),
            "worst_member": int(np.argmax(dist)),
            "members": members,
            # the features' entries (collisions: issue #11, communication: issue 13)
            **{k: v for f in features for k, v in (f.ensemble_summary(self) or {}).items()},
            "wall_time": {k: float(v) for k, v in self.wall_time.items()},
            "agent_steps_per_s": float(self.size * self.agents.shape[2] * self.problem.n_steps
                                       / max(self.wall_time.get("run_s", 0.0), 1e-12)),
            "config": self.config.to_dict(),
            "versions": package_versions(),
        }

    def plot(self) -> dict:
        """Figures of the spread over members: observer errors (median and min-max band of each
        member's worst follower) and histograms of the settling times beside the bounds."""
        from ..plots.ensemble import ensemble_figures

        return ensemble_figures(self)

    def save(self, out_dir: str | os.PathLike, figures: bool = True, formats=("png",),
             dpi: float | None = None) -> dict[str, Path]:
        """Write ``timeseries.npz`` (batch-first arrays), ``summary.json`` and the figures, all or
        nothing (:func:`.run_output.save_run`)."""
        from .run_output import save_run

        return save_run(self, out_dir, figures, formats, dpi)


def format_ensemble_summary(summary: dict, out_dir: Path | None = None, files=()) -> str:
    """The short human summary ``ti-encircle run`` prints for an ensemble."""
    lines = [f"ensemble of {summary['ensemble_size']} members, {summary['n_followers']} followers each, "
             f"{summary['agent_steps_per_s']:.3g} agent-steps/s"]
    for which, bound in (("target_observer", "T1_max"), ("leader_observer", "T2_max")):
        st = summary["settling_time"][which]
        body = (f"median {st['q50']:.4g} s, 95% {st['q95']:.4g} s, max {st['max']:.4g} s"
                if "q50" in st else "no member settled")
        lines.append(f"  {which.replace('_', ' ')}: {st['settled_fraction']:.0%} settled; {body}; "
                     f"bound {summary[bound]:.4g} s")
        note = bound_text(summary, bound)  # issue 28: whether the bound's hypotheses hold
        if note:
            lines.append(f"    {bound.replace('_', '')} {note}")
    lines.append(f"  converged (both observers): {summary['fraction_converged']:.0%}; worst final distance "
                 f"error {summary['worst_final_distance_error']:.3g} m (member {summary['worst_member']})")
    wt = summary["wall_time"]
    for place in REPORT_PLACES:  # the features' lines (communication: issue 13)
        for f in report_order(place):
            lines += f.ensemble_report_lines(summary)
    lines.append(f"  wall time: compile {wt.get('compile_s', 0):.2f} s, run {wt.get('run_s', 0):.3f} s")
    if out_dir is not None:
        lines.append(f"  wrote {out_dir}/: " + ", ".join(sorted(Path(f).name for f in files)))
    return "\n".join(lines)
