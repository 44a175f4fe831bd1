"""An ensemble split into chunks of members, run by an executor (``ti-encircle run --workers N``).

The members of an ensemble are independent: each chunk of members runs as one case of
:mod:`.executors` (task :func:`.tasks.ensemble_members`), and the driver
joins the chunks in member order into one :class:`~ti_encircle.results.ensemble.EnsembleResult`. Member b
starts from the state the whole ensemble gives it (every member's draws are the whole ensemble's,
:func:`~ti_encircle.problem.batch.batch_problem`) and runs with the same launch, so the result is the
unsplit run's, member for member, however the members are split (wall times aside: ``run_s`` is
the driver's wall time over all chunks, ``compile_s`` the largest of the chunks').
"""

from __future__ import annotations

import math
import time

import numpy as np

from .executors import CHUNKS_PER_WORKER, CaseSpec, Executor, estimate_cost

__all__ = ["member_chunks", "check_splittable", "simulate_split"]


def member_chunks(size: int, n_chunks: int) -> list[range]:
    """``size`` members in ``min(size, n_chunks)`` contiguous ranges of (nearly) equal length."""
    n = max(1, min(int(size), int(n_chunks)))
    per = math.ceil(size / n)
    return [range(lo, min(size, lo + per)) for lo in range(0, size, per)]


def check_splittable(cfg) -> None:
    """Raise ConfigError unless ``cfg`` (a ScenarioConfig) is a Taichi ensemble."""
    from ..errors import ConfigError

    if cfg.ensemble is None:
        raise ConfigError(["ensemble: --workers/--scheduler with run split an ensemble's members "
                           "across workers; this scenario has no ensemble section (run it without "
                           "them; sweep and compare take them too)"])
    if cfg.integration.backend == "numpy":
        raise ConfigError(["integration.backend: the numpy reference runs one member at a time; "
                           "an ensemble needs backend taichi (or remove the ensemble section)"])


def simulate_split(cfg, executor: Executor, n_chunks: int | None = None):
    """Run the ensemble of ``cfg`` in chunks of members on ``executor``.

    Parameters
    ----------
    cfg : ScenarioConfig
        With an ``ensemble`` section and the Taichi backend.
    executor : Executor
    n_chunks : int, optional
        Number of member chunks; default ``CHUNKS_PER_WORKER`` per worker of the executor.

    Returns
    -------
    EnsembleResult
        Equal to ``simulate(cfg)``'s, wall times aside.

    Raises
    ------
    ConfigError, SimulationError
        As :func:`ti_encircle.simulate` (the first failed chunk's error).
    """
    from ..results.ensemble import EnsembleResult
    from ..problem.batch import batch_problem
    from ..results.fields import OPTIONAL_ARRAYS
    from ..errors import ConfigError, SimulationError
    from ..problem.build import build_problem
    from ..core.gains import fixed_time_bounds
    from ..problem.scheme_choice import choose_scheme
    from .cases import case_key
    from ..topology import build_topology

    check_splittable(cfg)  # its memory was estimated when cfg was validated (ti_encircle.problem.memory)
    topology = build_topology(cfg)
    choice = choose_scheme(cfg, topology)  # integration.scheme: auto, as simulate resolves it
    from ..problem.time_limit import check_time

    check_time(cfg, topology, choice.scheme)  # refused above the time limit (one process's time)
    problem = batch_problem(build_problem(cfg, topology, scheme=choice.scheme), cfg.ensemble)
    t1, t2 = fixed_time_bounds(cfg, topology)
    size = int(cfg.ensemble.size)
    if n_chunks is None and hasattr(executor, "start"):
        executor.start()  # a cluster's number of workers is known once it is reached
    chunks = member_chunks(size, n_chunks or CHUNKS_PER_WORKER * executor.n_workers)
    key = case_key(cfg)
    per_member = estimate_cost(cfg) / size
    config = cfg.to_dict()
    specs = [CaseSpec(f"{key}:{r.start}-{r.stop}", "ensemble_members", config, (r.start, r.stop),
                      per_member * len(r)) for r in chunks]
    parts: dict[int, dict] = {}
    t0 = time.perf_counter()
    failed: dict[int, object] = {}
    for out in executor.run(specs):
        start = int(out.key.rpartition(":")[2].split("-")[0])
        if out.ok:
            parts[start] = out.value
        else:
            failed[start] = out
    if failed:  # the lowest member's failure, as the unsplit run reports it
        out = failed[min(failed)]
        if out.error_type == "ConfigError":
            raise ConfigError(out.error_lines or [out.error])
        raise SimulationError(out.error)
    wall = {"compile_s": max(p["wall"]["compile_s"] for p in parts.values()),
            "run_s": time.perf_counter() - t0}
    ordered = [parts[r.start] for r in chunks]

    def cat(name):
        return np.concatenate([p[name] for p in ordered], axis=0)

    stats = {k: np.concatenate([p["stats"][k] for p in ordered]) for k in ordered[0]["stats"]}
    return EnsembleResult(
        config=cfg, topology=topology, problem=problem, t=ordered[0]["t"], target=cat("target"),
        agents=cat("agents"), u=cat("u"), s=cat("s"), target_obs_error=cat("target_obs_error"),
        leader_obs_error=cat("leader_obs_error"), final_state=cat("final_state"), stats=stats,
        t1_max=t1, t2_max=t2, wall_time=wall, scheme_choice=choice,
        **{k: cat(k) for k in OPTIONAL_ARRAYS if k in ordered[0]})  # output.observer_components
