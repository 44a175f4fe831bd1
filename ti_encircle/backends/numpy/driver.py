"""The run loop's pieces shared by both schemes of the NumPy reference, and its entry point.

:func:`run_reference` runs ``problem.scheme`` (:mod:`.explicit` or :mod:`.implicit`) and returns a
:class:`~ti_encircle.backends.contract.RawRun`; :func:`check_finite` names a non-finite entry;
:func:`finish_records` checks the record schedule; :func:`raw_run` builds the contract's record.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ...errors import SimulationError
from ...problem.build import STATE_COLUMNS, Problem
from ..contract import CollisionStats, RawRun, SolverStats, StepStats

#: ``progress(steps_done)`` is called every this many outer steps (and once at the end).
PROGRESS_EVERY = 5000

TARGET_COLUMNS = ("p[x]", "p[y]", "v[x]", "v[y]", "a[x]", "a[y]")


def agent_name(row: int) -> str:
    return "leader" if row == 0 else f"follower {row}"


def check_finite(
    x: np.ndarray, target: np.ndarray, k: int, dt: float, j: int, n: int, scheme: str = "explicit"
) -> None:
    """Raise SimulationError naming the first non-finite entry (time, agent, quantity)."""
    # Fast path: the sum of a finite array is finite unless it overflows; confirm on failure.
    if math.isfinite(float(x.sum()) + float(target.sum())):
        return
    bad_t = np.flatnonzero(~np.isfinite(target))
    bad_x = np.argwhere(~np.isfinite(x))
    if bad_t.size == 0 and bad_x.size == 0:
        return  # the sum overflowed, every entry is finite
    when = f"t = {k * dt:.9g} s (outer step {k}, sub-step {j} of {n})"
    if bad_x.size:
        row, col = (int(v) for v in bad_x[0])
        what = f"{agent_name(row)}, {STATE_COLUMNS[col]} = {float(x[row, col]):.4g}"
        more = len(bad_x) + len(bad_t) - 1
    else:
        col = int(bad_t[0])
        what = f"target, {TARGET_COLUMNS[col]} = {float(target[col]):.4g}"
        more = len(bad_t) - 1
    also = f" ({more} more non-finite entries)" if more > 0 else ""
    if scheme == "explicit":
        remedy = (
            "The explicit scheme became unstable: use a smaller dt, a smaller "
            "integration.substep_limit (<= 0.5), smaller initial observer errors or smaller "
            "observer gains."
        )
    else:
        remedy = (
            "The implicit scheme overflowed: check the initial state and the gains, or use a "
            "smaller dt."
        )
    raise SimulationError(f"non-finite state at {when}: {what}{also}. {remedy}")


def finish_records(ri: int, record_steps: np.ndarray, n_steps: int, progress) -> None:
    """End of a run: every record step must have been met; report the last progress."""
    if ri != len(record_steps):
        raise ValueError(
            f"record_steps must be sorted and within 0..n_steps={n_steps}: {record_steps}"
        )
    if progress is not None:
        progress(n_steps)


def raw_run(t: np.ndarray, rec: dict, final_state: np.ndarray, final_target: np.ndarray,
            stats: dict, solver: dict | None = None, collisions: dict | None = None) -> RawRun:
    """A :class:`RawRun` (B = 1) from one run's records ``rec`` (``target``, ``agents``, ``u``,
    ``s``, ``target_obs_error``, ``leader_obs_error``, without the batch axis), its final state
    and its statistics (names of :class:`StepStats`, :class:`SolverStats` and
    :class:`CollisionStats`, Python scalars)."""
    one = lambda v: np.asarray(v)[None]  # noqa: E731  the batch axis B = 1
    return RawRun(
        t=t, **{k: one(v) for k, v in rec.items()}, final_state=one(final_state),
        final_target=one(final_target), stats=StepStats(**{k: one(v) for k, v in stats.items()}),
        solver=None if solver is None else SolverStats(**{k: one(v) for k, v in solver.items()}),
        collisions=None if collisions is None else CollisionStats(
            **{k: one(v) for k, v in collisions.items()}))


def run_reference_raw(problem: Problem, progress: Callable[[int], None] | None = None,
                      solver: str = "coloured") -> RawRun:
    """Run ``problem.scheme`` (batch 1) with NumPy/SciPy; see :func:`run_reference`."""
    scheme = getattr(problem, "scheme", "explicit")
    if scheme not in ("explicit", "implicit"):
        raise ValueError(f"unknown scheme {scheme!r}: use 'explicit' or 'implicit'")
    from . import explicit, implicit  # the schemes import this module

    if scheme == "implicit":
        return implicit.run_implicit(problem, progress=progress, solver=solver)
    return explicit.run_explicit(problem, progress=progress)


def run_reference(problem: Problem, progress: Callable[[int], None] | None = None,
                  solver: str = "coloured") -> dict:
    """Run the scheme ``problem.scheme`` on a single (B = 1) problem with NumPy/SciPy.

    ``"explicit"`` runs :func:`.explicit.run_explicit`, ``"implicit"``
    :func:`.implicit.run_implicit`. This is :func:`run_reference_raw` in the plain-mapping form
    of :meth:`RawRun.as_dict` (no batch axis, Python scalars in ``stats``).

    Parameters
    ----------
    problem : Problem
        ``batch`` must be 1; the leading batch axis of ``state0`` etc. is dropped in the output.
    progress : callable, optional
        ``progress(steps_done)`` every :data:`PROGRESS_EVERY` outer steps and at the end.
    solver : {"coloured", "jacobi"}
        Implicit scheme only: the observer solver, Gauss-Seidel by colour classes of a greedy
        colouring, or Jacobi (see :class:`.observer_solve.ObserverSolver`).
        Ignored by the explicit scheme.

    Returns
    -------
    dict
        ``t`` (R,) s = ``record_steps * dt``; ``target`` (R, 6); ``agents`` (R, N, 6);
        ``u`` (R, N, 2) and ``s`` (R, N, 2) evaluated at the recorded states;
        ``target_obs_error`` (R, M), ``leader_obs_error`` (R, M);
        ``final_state`` (N, 20); ``final_target`` (6,);
        ``stats``: ``last_exceed_target``, ``last_exceed_leader`` (int, largest outer step k in
        0..n_steps whose max over followers of the observer error exceeds ``settle_tol``, -1 if
        none), ``peak_abs_u`` (float, max |u component| over every evaluation, sub-steps and the
        final state included), ``substeps_total`` (int, sum of n_k), ``substeps_max`` (int).
        The implicit scheme adds ``sweeps_total``, ``sweeps_max`` (int, observer sweeps per
        step), ``unconverged_steps`` (int, steps that stopped at ``implicit_max_sweeps`` without
        reaching ``implicit_tol``) and ``unconverged_max_change`` (float, the largest final sweep
        change of those, 0.0 if none); its ``substeps_total`` is n_steps, ``substeps_max`` 1.

    Raises
    ------
    SimulationError
        On a non-finite state, or when the sub-step rule needs more than ``max_substeps``.
    ValueError
        If ``problem.batch != 1``, or the scheme or solver is unknown.
    """
    return run_reference_raw(problem, progress, solver).as_dict()
