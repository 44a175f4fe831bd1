"""What a backend returns: :class:`RawRun`, batch-first, with typed statistics.

Both backends (the Taichi engine and the NumPy reference) return a :class:`RawRun` whose arrays
all carry a leading ensemble axis B (B = 1 for one run; the NumPy reference always runs B = 1).
:mod:`ti_encircle.results.single` and :mod:`ti_encircle.results.ensemble` consume it. The statistics are typed:
:class:`StepStats` for every run, :class:`SolverStats` for the implicit scheme's observer solve
(``None`` for the explicit scheme), with :class:`NewtonStats` for the Taichi engine's Newton-CG
solver (``None`` for the NumPy reference, whose solver has no Newton steps).

The plain mapping of statistics (:meth:`RawRun.stats_dict`, names as in ``summary.json`` and the
``stats.<name>`` entries of ``timeseries.npz``) is the form results keep and files store;
:meth:`SolverStats.from_stats` reads that form back.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from ..results.fields import BATCH_ARRAYS, OPTIONAL_ARRAYS

__all__ = ["CollisionStats", "NewtonStats", "RawRun", "SolverStats", "StepStats"]


def _member(value: np.ndarray, b: int):
    v = np.asarray(value)[b]
    if v.dtype.kind == "U":  # the switching graph record (issue 13)
        return str(v)
    return float(v) if v.dtype.kind == "f" else int(v)


@dataclass
class StepStats:
    """Statistics accumulated at every step, each an array of shape (B,).

    Attributes
    ----------
    last_exceed_target, last_exceed_leader : ndarray of int64
        The last outer step k (0..n_steps) at which the largest target- (leader-) observer error
        over followers exceeded ``settle_tol``; -1 if none.
    peak_abs_u : ndarray of float64
        max |u component| over every evaluation, m/s^2.
    substeps_total, substeps_max : ndarray of int64
        Sum and maximum of the sub-step counts n_k (the implicit scheme: n_steps and 1).
    """

    last_exceed_target: np.ndarray
    last_exceed_leader: np.ndarray
    peak_abs_u: np.ndarray
    substeps_total: np.ndarray
    substeps_max: np.ndarray


@dataclass
class NewtonStats:
    """The Taichi engine's Newton-CG observer solver, each an array of shape (B,): the
    over-relaxation at the end and how often it was cut (``omega_final``, ``omega_cuts``),
    Newton steps and CG iterations in all (``newton_total``, ``cg_total``) and CG iterations of
    the worst step (``cg_max``)."""

    omega_final: np.ndarray
    omega_cuts: np.ndarray
    newton_total: np.ndarray
    cg_total: np.ndarray
    cg_max: np.ndarray


@dataclass
class SolverStats:
    """The implicit scheme's observer solve, each an array of shape (B,).

    Attributes
    ----------
    sweeps_total, sweeps_max : ndarray of int64
        Observer sweeps in all and in the worst step.
    unconverged_steps : ndarray of int64
        Steps that stopped at ``implicit_max_sweeps`` above ``implicit_tol``.
    unconverged_max_change : ndarray of float64
        The largest final sweep change of those (0 if none).
    newton : NewtonStats or None
        The Taichi engine's Newton-CG statistics; None for the NumPy reference.
    """

    sweeps_total: np.ndarray
    sweeps_max: np.ndarray
    unconverged_steps: np.ndarray
    unconverged_max_change: np.ndarray
    newton: NewtonStats | None = None

    @classmethod
    def from_stats(cls, stats: Mapping) -> SolverStats | None:
        """The solver statistics held in a statistics mapping (:meth:`RawRun.stats_dict`, or one
        read back from a run folder), or None where the run was explicit. Values keep their
        shape (scalars for one run)."""
        if "sweeps_total" not in stats:
            return None
        newton = None
        if "newton_total" in stats:
            newton = NewtonStats(**{f.name: stats[f.name] for f in fields(NewtonStats)})
        names = [f.name for f in fields(cls) if f.name != "newton"]
        return cls(**{n: stats[n] for n in names}, newton=newton)


@dataclass
class CollisionStats:
    """Proximity over every outer step's state t_k, k = 0..n_steps (docs/collisions.md), each an
    array of shape (B,); present where the problem measures proximity (``problem.proximity``).

    Attributes
    ----------
    collision_min_distance : ndarray of float64
        The smallest distance between two agents (or an agent and the target, where it is an
        obstacle) over all steps, m; ``inf`` if no pair came within the search radius.
    collision_pair_i, collision_pair_j : ndarray of int64
        That pair, i < j (j = N: the target); -1 if none.
    collision_min_step : ndarray of int64
        The outer step k of that minimum (the first, on ties); -1 if none.
    collision_steps : ndarray of int64
        Steps with at least one pair closer than ``2 vehicle.radius``.
    collision_max_pairs : ndarray of int64
        The largest number of such pairs at one step.
    collision_first_step : ndarray of int64
        The first step with a collision; -1 if none.
    """

    collision_min_distance: np.ndarray
    collision_pair_i: np.ndarray
    collision_pair_j: np.ndarray
    collision_min_step: np.ndarray
    collision_steps: np.ndarray
    collision_max_pairs: np.ndarray
    collision_first_step: np.ndarray


@dataclass
class RawRun:
    """One backend run, batch-first (B members; B = 1 for a single run).

    Attributes
    ----------
    t : ndarray, shape (R,)
        Recorded times, s.
    target : ndarray, shape (B, R, 6)
        Target state (p, v, a).
    agents : ndarray, shape (B, R, N, 6)
        Agents' (p, v, a); row 0 the leader.
    u, s : ndarray, shape (B, R, N, 2)
        Control (21) and sliding surface (20) at the recorded states.
    target_obs_error, leader_obs_error : ndarray, shape (B, R, M)
        max over levels of ||observer - truth||, m.
    final_state : ndarray, shape (B, N, 20)
        The last state, layout of :mod:`ti_encircle.problem.build`.
    final_target : ndarray, shape (B, 6)
    stats : StepStats
    solver : SolverStats or None
        The implicit scheme's observer solve; None for the explicit scheme.
    collisions : CollisionStats or None
        Proximity over every step; None where the problem does not measure it.
    links : tuple of ndarray or None
        Imperfect communication (issue 13): packets delivered and sent over the steps
        0 .. n_steps - 1, (B,) int64 each; None without a ``communication`` section.
    target_obs_components, leader_obs_components : ndarray, shape (B, R, M, 3, 2), or None
        With ``output.observer_components``: per follower, level (p, v, a) and axis (x, y),
        phi - x_T of observer (9) and hat - x_0 of observer (16), m (m/s, m/s^2); else None.
    min_distance, colliding_pairs : ndarray, shape (B, R), or None
        With proximity measured (``vehicle`` or ``safety``): per record, the closest pair's
        distance (m; inf where no pair is within the search radius) and the number of pairs
        closer than two vehicle radii (int64); else None.
    slot_of : ndarray of int64, shape (B, N), or None
        With ``controller.slots: {assign: bearing}``: the slot index of every agent (agent i's
        slot at theta0 + 2 pi slot_of[i] / N; the leader's 0); None where agent i holds slot i.
    """

    t: np.ndarray
    target: np.ndarray
    agents: np.ndarray
    u: np.ndarray
    s: np.ndarray
    target_obs_error: np.ndarray
    leader_obs_error: np.ndarray
    final_state: np.ndarray
    final_target: np.ndarray
    stats: StepStats
    solver: SolverStats | None = None
    collisions: CollisionStats | None = None
    #: imperfect communication (issue 13): (delivered, sent) packets per member, (B,) int64 each
    links: tuple | None = None
    #: switching graphs (issue 13): per member its graph record, (B,) str
    #: (:meth:`ti_encircle.features.switching.spec.GraphLog.to_json`); None without switching
    switching: np.ndarray | None = None
    #: the safety filter (``safety.method: cbf``): per member the evaluations whose programme was
    #: infeasible (relaxed) and the largest relaxation of a row, m/s^2, (B, 2) float64; None
    #: without it
    safety_filter: np.ndarray | None = None
    #: the sampled scheme (docs/sampled.md): messages sent (send events of the agents) over the
    #: steps 0 .. n_steps - 1, (B,) int64; None for the other schemes
    messages: np.ndarray | None = None
    target_obs_components: np.ndarray | None = None
    leader_obs_components: np.ndarray | None = None
    #: with proximity measured: (B, R) the closest pair's distance, m, and the colliding pairs
    min_distance: np.ndarray | None = None
    colliding_pairs: np.ndarray | None = None
    #: with ``controller.slots: {assign: bearing}``: (B, N) the slot index of every agent
    slot_of: np.ndarray | None = None

    #: The recorded arrays with a batch axis, in the order of :class:`RawRun`
    #: (:mod:`ti_encircle.results.fields`).
    ARRAYS = BATCH_ARRAYS
    #: Arrays a run records only when asked (None otherwise), batch-first like :data:`ARRAYS`.
    OPTIONAL_ARRAYS = OPTIONAL_ARRAYS

    def optional_arrays(self) -> tuple[str, ...]:
        """The names of :data:`OPTIONAL_ARRAYS` this run holds."""
        return tuple(k for k in self.OPTIONAL_ARRAYS if getattr(self, k) is not None)

    @property
    def batch(self) -> int:
        """B, the number of members."""
        return int(self.final_state.shape[0])

    def stats_dict(self, member: int | None = None) -> dict:
        """The statistics as one flat mapping of their names: arrays of shape (B,), or, for
        ``member=b``, that member's values as Python ints and floats."""
        out = {f.name: getattr(self.stats, f.name) for f in fields(StepStats)}
        if self.solver is not None:
            sv = self.solver
            out.update({f.name: getattr(sv, f.name) for f in fields(SolverStats) if f.name != "newton"})
            if sv.newton is not None:
                out.update({f.name: getattr(sv.newton, f.name) for f in fields(NewtonStats)})
        if self.collisions is not None:
            out.update({f.name: getattr(self.collisions, f.name) for f in fields(CollisionStats)})
        if self.links is not None:
            out["links_delivered"], out["links_sent"] = self.links
        if self.switching is not None:
            out["switching_log"] = self.switching
        if self.safety_filter is not None:
            out["cbf_infeasible_steps"] = self.safety_filter[:, 0].astype(np.int64)
            out["cbf_max_relaxation"] = self.safety_filter[:, 1].astype(np.float64)
        if self.messages is not None:
            out["messages_sent"] = self.messages
        if member is None:
            return out
        return {k: _member(v, member) for k, v in out.items()}

    def member(self, b: int) -> dict:
        """Member b as plain arrays without the batch axis (``t``, the arrays of :data:`ARRAYS`,
        ``stats`` from :meth:`stats_dict`): the form of one run's :class:`SimulationResult`."""
        out = {"t": self.t, **{k: getattr(self, k)[b] for k in self.ARRAYS + self.optional_arrays()}}
        out["stats"] = self.stats_dict(b)
        return out

    def replace(self, **changes) -> RawRun:
        """A copy with some fields replaced (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict:
        """The plain-mapping form of the run: for B = 1 :meth:`member` (no batch axis, Python
        scalars in ``stats``), for B > 1 the batch-first arrays with (B,) arrays in ``stats``."""
        if self.batch == 1:
            return self.member(0)
        out = {"t": self.t, **{k: getattr(self, k) for k in self.ARRAYS + self.optional_arrays()}}
        out["stats"] = self.stats_dict()
        return out
