"""What one case computes on a worker, and what it sends back: plain data, never engine objects.

Every task takes the case's resolved configuration as a dict (``ScenarioConfig.to_dict()``),
validates it again where it runs (the same schema, so the same configuration: the round trip is
exact) and returns JSON-able values and NumPy arrays. The executors of
:mod:`.executors` call them by name (``CaseSpec.task``), in this process or on a Dask
worker, so a study gets the same values whatever runs it.

- :func:`sweep_case`: one row's worth of ``ti-encircle sweep`` (the summary and the wall time).
- :func:`compare_case`: one run of ``ti-encircle compare`` (the summary, the graph's generator
  parameters and diameter, the worst observer errors over time).
- :func:`ensemble_members`: members ``lo .. hi - 1`` of an ensemble (the raw batch-first arrays).
"""

from __future__ import annotations

import re
import time
from typing import Any

import numpy as np

__all__ = ["sweep_case", "compare_case", "ensemble_members", "CompareRan"]


def _load(config: dict):
    from ..config import load_config

    return load_config(config)


def sweep_case(config: dict, keep_timeseries: bool = False, progress: bool = False) -> dict:
    """Simulate one sweep case.

    Parameters
    ----------
    config : dict
        The case's resolved configuration.
    keep_timeseries : bool
        Also send back the run's arrays (the experiment's ``keep: timeseries``).
    progress : bool
        Show the run's progress bar (in the driver's process: ``sweep`` without ``--quiet``, in
        process), and its time estimate when it is over a minute.

    Returns
    -------
    dict
        ``summary``: the run's ``summary`` (JSON-able); ``total_s``: the wall time of the whole
        ``simulate`` call (s); with ``keep_timeseries``, ``timeseries``: the bytes of the case's
        compressed ``.npz`` (:func:`ti_encircle.results.store.timeseries_bytes`), which the driver
        writes.
    """
    from .. import simulation

    cfg = _load(config)
    t0 = time.perf_counter()
    res = simulation.simulate(cfg, progress=progress)
    out = {"summary": res.summary, "total_s": time.perf_counter() - t0}
    if keep_timeseries:
        from ..results.store import timeseries_bytes

        out["timeseries"] = timeseries_bytes(res)
    return out


def compare_case(config: dict) -> dict:
    """Simulate one run of ``compare``.

    Returns
    -------
    dict
        ``summary``; ``params`` (the graph generator's parameters) and ``diameter`` of the
        topology; ``t`` (R,) s; ``target_error_max``, ``leader_error_max`` (R,): the largest
        error of observer (9) / (16) over the followers at each recorded time.
    """
    from .. import simulation

    res = simulation.simulate(_load(config))
    return {
        "summary": res.summary,
        "params": dict(res.topology.params),
        "diameter": res.topology.diameter,
        "t": np.asarray(res.t, dtype=np.float64),
        "target_error_max": np.max(res.target_obs_error, axis=1),
        "leader_error_max": np.max(res.leader_obs_error, axis=1),
    }


class CompareRan:
    """A finished compare run as :mod:`ti_encircle.studies.compare` reads it into its row (driver side).

    Attributes ``summary``, ``config`` (the driver's validated configuration), ``topology``
    (``params`` and ``diameter``), ``t``, ``target_error_max``, ``leader_error_max``.
    """

    class _Graph:
        def __init__(self, params: dict, diameter):
            self.params = params
            self.diameter = diameter

    def __init__(self, value: dict, config: Any):
        self.summary = value["summary"]
        self.config = config
        self.topology = self._Graph(value["params"], value["diameter"])
        self.t = value["t"]
        self.target_error_max = value["target_error_max"]
        self.leader_error_max = value["leader_error_max"]


_MEMBER = re.compile(r"\(ensemble member (\d+)\)")
_STEP = re.compile(r"\(step [^)]*\)")


def ensemble_members(config: dict, lo: int, hi: int) -> dict:
    """Run members ``lo .. hi - 1`` of the configuration's ensemble.

    The members start from the states the whole ensemble would give them
    (:func:`ti_encircle.problem.batch.batch_problem` with ``members``) and run with the launch the
    whole ensemble would use, so every member's result is the one of the unsplit run.

    Returns
    -------
    dict
        The engine's raw batch-first arrays for the chunk (``t`` (R,), ``target`` (b, R, 6),
        ``agents`` (b, R, N, 6), ``u``, ``s`` (b, R, N, 2), ``target_obs_error``,
        ``leader_obs_error`` (b, R, M), ``final_state`` (b, N, 20), ``stats`` of (b,) arrays),
        ``wall`` (``compile_s``, ``run_s``) and ``members`` = [lo, hi].

    Raises
    ------
    SimulationError
        A member failed; the message names its member number in the whole ensemble.
    """
    from ..backends.taichi.engine import Engine
    from ..problem.batch import batch_problem
    from ..errors import SimulationError
    from ..problem.build import build_problem
    from ..topology import build_topology

    from ..problem.scheme_choice import choose_scheme

    cfg = _load(config)
    topology = build_topology(cfg)
    scheme = choose_scheme(cfg, topology).scheme  # integration.scheme: auto, as simulate resolves it
    problem = batch_problem(build_problem(cfg, topology, scheme=scheme), cfg.ensemble,
                            members=range(lo, hi))
    launch = cfg.integration.launch
    if launch == "auto" and cfg.ensemble.size > 1:
        launch = "fused_loop"  # what the whole batch runs with (engine.choose_launch)
    engine = Engine(launch=launch)
    try:
        run = engine.run_raw(problem)
    except SimulationError as exc:
        msg = str(exc)
        if _MEMBER.search(msg):
            msg = _MEMBER.sub(lambda m_: f"(ensemble member {lo + int(m_.group(1))})", msg)
        elif _STEP.search(msg):  # a chunk of one member: the engine does not say which
            msg = _STEP.sub(lambda m_: f"{m_.group(0)} (ensemble member {lo})", msg, count=1)
        else:
            msg = f"ensemble member {lo}: {msg}"
        raise SimulationError(msg) from None
    raw = {"t": run.t, **{k: getattr(run, k) for k in run.ARRAYS + run.optional_arrays()
                          if k != "final_target"}, "stats": run.stats_dict()}
    raw["wall"] = {"compile_s": engine.compile_s, "run_s": engine.run_s}
    raw["members"] = [lo, hi]
    return raw
