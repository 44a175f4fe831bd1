"""The run loop's pieces shared by both schemes of the NumPy reference.

:func:`check_finite` names a non-finite entry; :func:`finish_records` checks the record schedule;
:func:`raw_run` builds the contract's record (:class:`~ti_encircle.backends.contract.RawRun`).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import SimulationError
from ...problem.build import STATE_COLUMNS
from ..contract import RawRun, SolverStats, StepStats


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
            stats: dict, solver: dict | None = None) -> RawRun:
    """A :class:`RawRun` (B = 1) from one run's records ``rec`` (``target``, ``agents``, ``u``,
    ``s``, ``target_obs_error``, ``leader_obs_error``, without the batch axis), its final state
    and its statistics (names of :class:`StepStats` and :class:`SolverStats`, Python scalars);
    the features' fields are added by the caller (their stages' ``raw_fields``)."""
    one = lambda v: np.asarray(v)[None]  # noqa: E731  the batch axis B = 1
    return RawRun(
        t=t, **{k: one(v) for k, v in rec.items()}, final_state=one(final_state),
        final_target=one(final_target), stats=StepStats(**{k: one(v) for k, v in stats.items()}),
        solver=None if solver is None else SolverStats(**{k: one(v) for k, v in solver.items()}))
