"""Running a study's cases: on an executor, one outcome at a time, going on or stopping at a failure.

The executors of :mod:`.executors` (in this process, or a Dask cluster with
``--workers`` / ``--scheduler``) run the cases; :func:`run_cases` hands each outcome to the study's
``record`` as it finishes (``ti-encircle sweep`` writes a row per case there, atomically, so that a
rerun resumes by case key, :mod:`ti_encircle.studies.resume`), and either records failures and goes
on (``on_failure="continue"``, the sweep) or stops at the first (``"abort"``, compare). Closing the
outcomes on the way out cancels the cases still running.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Literal

__all__ = ["run_cases", "case_specs", "run_local"]


def case_specs(keyed_configs: Iterable[tuple[str, object]], task: str, args: tuple = ()) -> list:
    """One :class:`~.executors.CaseSpec` per (key, validated config), cost estimated."""
    from .executors import CaseSpec, estimate_cost

    return [CaseSpec(k, task, cfg.to_dict(), args=args, cost=estimate_cost(cfg))
            for k, cfg in keyed_configs]


def run_cases(specs: Sequence, record: Callable, executor=None, *,
              on_failure: Literal["continue", "abort"] = "continue",
              abort: Callable | None = None, skip: Iterable[str] = ()) -> list:
    """Run ``specs`` (those whose key is not in ``skip``) and pass each outcome to ``record``.

    Parameters
    ----------
    specs : sequence of CaseSpec
    record : callable
        ``record(outcome)``, called in the order the cases finish (a failed outcome too, unless
        ``on_failure="abort"``).
    executor : Executor, optional
        Default: :class:`~.executors.InProcessExecutor`.
    on_failure : {"continue", "abort"}
        ``"abort"``: the first failed outcome raises ``abort(outcome)`` (default a
        :class:`~ti_encircle.errors.SimulationError` with its message); the others are cancelled.
    skip : iterable of str
        Case keys already finished (a resumed study).

    Returns
    -------
    list of Outcome
        The failed outcomes (empty with ``"abort"``).
    """
    from ..errors import SimulationError
    from .executors import InProcessExecutor

    if on_failure not in ("continue", "abort"):
        raise ValueError(f"on_failure must be 'continue' or 'abort', got {on_failure!r}")
    skip = set(skip)
    todo = [s for s in specs if s.key not in skip]
    outcomes = (executor or InProcessExecutor()).run(todo)
    failed = []
    try:
        for out in outcomes:
            if not out.ok:
                if on_failure == "abort":
                    raise abort(out) if abort is not None else SimulationError(out.error)
                failed.append(out)
            record(out)
    finally:
        outcomes.close()  # cancels what is still running
    return failed


def run_local(items: Iterable, fn: Callable, on_error: Callable, errors=None) -> list:
    """``fn(item)`` for each item in this process, in order; where it raises one of ``errors``
    (default :class:`~ti_encircle.errors.TiEncircleError`), ``on_error(item, exc)`` and go on.

    For studies whose cases must run in the driver (``ti-encircle bench`` times them there).
    Returns the results of the items that succeeded, in order.
    """
    from ..errors import TiEncircleError

    errors = errors or TiEncircleError
    done = []
    for item in items:
        try:
            done.append(fn(item))
        except errors as exc:
            on_error(item, exc)
    return done
