"""Batched ensembles: B perturbed copies of a single-member problem (``ensemble:`` of a scenario).

``ensemble: {size: B, seed: S, perturb: {observer_error: [lo, hi], follower_offset: R}}``:

- ``observer_error``: every member's observers start at the truth plus an offset of magnitude
  ``E_b`` (drawn log-uniformly in [lo, hi] m, once per member) in a uniformly drawn direction,
  per follower, level and observer; this replaces ``observers.init``;
- ``follower_offset``: every follower's initial position moves by a vector drawn uniformly in a
  disk of radius R (m), per member;
- ``follower_layout: true``: member b's followers start from the layout ``followers.init`` drawn
  with seed ``init.seed + b``, so that member b is the single run with that seed (a
  ``jittered_grid`` start stays collision-free in every member).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .build import PHI, PSI, Problem, apply_slots, layout_positions


def batch_problem(problem: Problem, ensemble, members: range | None = None) -> Problem:
    """B perturbed copies of a single-member problem (see the module docstring).

    Parameters
    ----------
    problem : Problem
        With ``batch == 1``.
    ensemble : EnsembleConfig
    members : range, optional
        Only these members (a chunk of an ensemble split across workers). Every member's draws are
        those of the whole ensemble (all ``ensemble.size`` members are drawn, then the chunk is
        taken), so member b starts from the same state however the ensemble is split.

    Returns
    -------
    Problem
        ``batch = ensemble.size`` (``len(members)``); ``state0`` (B, N, 20), ``params``
        (B, N, 18), ``leader_offset`` (B, 2), ``target0`` (B, 6); ``extra["observer_error"]``
        (B,) the drawn magnitudes (m) when observer errors are perturbed; with ``controller.slots:
        {assign: bearing}`` each member's slots from its own start (``slot_of`` (B, N)).
    """
    size = int(ensemble.size)
    sel = range(size) if members is None else members
    if sel.step != 1 or not 0 <= sel.start < sel.stop <= size:
        raise ValueError(f"members: need a contiguous range within 0..{size}, got {sel}")
    b = len(sel)
    rng = np.random.default_rng(ensemble.seed)
    m = problem.n_followers
    state0 = np.repeat(problem.state0, b, axis=0)
    target0 = np.repeat(problem.target0, b, axis=0)
    extra = dict(problem.extra)
    pert = ensemble.perturb
    if pert.observer_error is not None:
        lo, hi = (float(v) for v in pert.observer_error)
        mag = np.exp(rng.uniform(math.log(lo), math.log(hi), size=size))[sel.start:sel.stop]
        ang = rng.uniform(0.0, 2 * math.pi, size=(size, m, 2, 3))[sel.start:sel.stop]
        offs = mag[:, None, None, None, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        state0[:, 1:, PHI:PSI] = target0[:, None, :] + offs[:, :, 0].reshape(b, m, 6)
        state0[:, 1:, PSI:PSI + 6] = state0[:, :1, 0:6] + offs[:, :, 1].reshape(b, m, 6)
        extra["observer_error"] = mag
    if "follower_layout" in extra:
        init, count = extra.pop("follower_layout")
        for k, member in enumerate(sel):
            state0[k, 1:, 0:2] = layout_positions(init, count, int(init.seed) + member)
    if pert.follower_offset:
        rad = pert.follower_offset * np.sqrt(rng.uniform(size=(size, m))[sel.start:sel.stop])
        ang = rng.uniform(0.0, 2 * math.pi, size=(size, m))[sel.start:sel.stop]
        state0[:, 1:, 0] += rad * np.cos(ang)
        state0[:, 1:, 1] += rad * np.sin(ang)
    out = replace(
        problem, batch=b, state0=state0, target0=target0,
        params=np.repeat(problem.params, b, axis=0),
        leader_offset=np.repeat(problem.leader_offset, b, axis=0), extra=extra,
        comm=None if problem.comm is None else problem.comm.for_members(sel.start),  # issue 13
        # every feature whose draws are keyed by the member keeps each member's stream
        features={name: (spec.for_members(sel.start) if hasattr(spec, "for_members") else spec)
                  for name, spec in problem.features.items()},
    )
    apply_slots(out)  # controller.slots: bearing, from each member's own start
    return out
