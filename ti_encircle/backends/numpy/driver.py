"""The NumPy reference's entry points: :func:`run_reference` runs ``problem.scheme``
(:mod:`.explicit` or :mod:`.implicit`) and returns a :class:`~ti_encircle.backends.contract.RawRun`
(:func:`run_reference_raw`), or its arrays as a dict (the pieces both schemes share are in
:mod:`.loop`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ...problem.build import Problem
from ..contract import RawRun


def run_reference_raw(problem: Problem, progress: Callable[[int], None] | None = None,
                      solver: str = "coloured") -> RawRun:
    """Run ``problem.scheme`` (batch 1) with NumPy/SciPy; see :func:`run_reference`."""
    scheme = getattr(problem, "scheme", "explicit")
    if scheme not in ("explicit", "implicit", "sampled"):
        raise ValueError(f"unknown scheme {scheme!r}: use 'explicit', 'implicit' or 'sampled'")
    from . import explicit, implicit

    if scheme == "sampled":
        from .sampled import run_sampled

        return run_sampled(problem, progress=progress)
    if scheme == "implicit":
        raw = implicit.run_implicit(problem, progress=progress, solver=solver)
    else:
        raw = explicit.run_explicit(problem, progress=progress)
    if getattr(problem, "slot_of", None) is not None:  # controller.slots: bearing
        raw = raw.replace(slot_of=np.asarray(problem.slot_of, dtype=np.int64))
    return raw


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
