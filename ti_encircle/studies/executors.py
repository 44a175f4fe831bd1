"""Where a study's cases run: in this process, or on a Dask distributed cluster.

A study (``ti-encircle sweep``, ``compare``, an ensemble split into member chunks) hands an
executor a list of :class:`CaseSpec` -- plain, picklable data: a key, the name of a task of
:mod:`.tasks` and the case's resolved configuration as a dict -- and reads back one
:class:`Outcome` per case, in the order the cases finish. Writing the results (atomically, one
row per case, resumable) stays with the driver; workers only compute.

- :class:`InProcessExecutor`: the cases one after another in this process (the default).
- :class:`DaskExecutor`: the cases on a ``dask.distributed`` cluster, either a
  ``LocalCluster`` of N single-threaded worker processes it starts itself (``--workers N``) or an
  existing scheduler (``--scheduler ADDRESS``). Taichi is initialised once per worker process and
  its kernels compiled once per worker (the first engine a worker creates does it; later cases
  reuse them). Cases go out in chunks (:func:`plan_chunks`) so that scheduling overhead stays
  small; a worker that dies has its chunk redone elsewhere, the cases of a chunk that killed
  workers repeatedly are retried one by one, and a case that still kills its worker is reported
  failed.

Both run the same task functions on the same configuration dicts, so the results are identical
whatever the executor (wall times aside). ``dask[distributed]`` is the optional extra
``distributed`` (``pip install 'ti_encircle[distributed]'``).
"""

from __future__ import annotations

import importlib
import logging
import os
import time
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Callable, Optional, Union

from ..errors import TiEncircleError

__all__ = [
    "CaseSpec",
    "Outcome",
    "Executor",
    "InProcessExecutor",
    "DaskExecutor",
    "MissingDependencyError",
    "ClusterError",
    "estimate_cost",
    "plan_chunks",
    "run_spec",
    "run_chunk",
    "require_distributed",
    "add_executor_arguments",
    "executor_from_args",
]

#: Chunks per worker the planner aims for (more chunks balance the load better).
CHUNKS_PER_WORKER = 4
#: Largest estimated cost of a chunk of several cases (agent-steps, overhead included; about a
#: second of work on one core): a case costs at least tens of ms, a Dask task a few ms, so a few
#: short cases per task keep the overhead small, and any long case outweighs every chunk of short
#: ones (it goes out first).
MAX_CHUNK_COST = 1e6
#: A case's fixed cost in agent-step equivalents (building the graph and problem, the summary).
CASE_OVERHEAD = 2e5
#: Times a task may be on a worker that dies before Dask gives up on it (a LocalCluster we start).
ALLOWED_FAILURES = 2
#: Environment of the worker processes of a LocalCluster we start: one Taichi thread each.
WORKER_ENV = {"TI_CPU_MAX_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "OPENBLAS_NUM_THREADS": "1"}

#: Dask settings of a LocalCluster we start (its scheduler and nannies run in this process; the
#: workers inherit them): one case at a time per worker, no statistical profiler (sampling the stack every 10 ms made Taichi's
#: first kernel compile about 20x slower), and the event-loop tick and system monitor at 1 s and
#: 2 s instead of 20 ms and 0.5 s (they cost this process ~7 % of a core while it waits; 2.2 s
#: against 0.75 s of CPU per 30 s idle, measured).
LOCAL_CLUSTER_CONFIG = {
    "distributed.scheduler.allowed-failures": ALLOWED_FAILURES,
    "distributed.worker.profile.enabled": False,
    # a worker holds only the case it runs: when it dies, only that case is blamed (with the
    # default 1.1 a queued case beside one that kills its worker could be reported failed too)
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}

_INSTALL_HINT = "pip install 'ti_encircle[distributed]' (it installs dask[distributed])"


class MissingDependencyError(TiEncircleError):
    """An optional dependency a requested feature needs is not installed."""


class ClusterError(TiEncircleError):
    """The Dask cluster of ``--scheduler`` cannot be reached or has no workers."""


@dataclass(frozen=True)
class CaseSpec:
    """One case as a worker receives it: plain, picklable data.

    Parameters
    ----------
    key : str
        Unique within a submission: the case's ``case_key`` (or ``case_key:lo-hi`` for a chunk of
        an ensemble's members).
    task : str or callable
        The name of a function of :mod:`.tasks` (or ``"module:function"``) called as
        ``task(config, *args)``; a callable is accepted for tests and library use.
    config : dict
        The resolved configuration (``ScenarioConfig.to_dict()``).
    args : tuple
        Further plain arguments of the task.
    cost : float
        Estimated work (agent-steps, :func:`estimate_cost`), for chunking and ordering.
    """

    key: str
    task: Union[str, Callable]
    config: dict
    args: tuple = ()
    cost: float = 1.0


@dataclass
class Outcome:
    """What came back for one case: its value, or a failure.

    ``error`` is the message of the :class:`~ti_encircle.errors.TiEncircleError` the task raised
    (``error_type`` its class name, ``error_lines`` a ConfigError's list of problems), or says that
    the worker running it died. ``worker`` names the process that ran it (``"local"`` in process);
    ``elapsed_s`` is the task's wall time (s).
    """

    key: str
    value: Any = None
    error: Optional[str] = None
    error_type: Optional[str] = None
    error_lines: Optional[list] = None
    worker: str = "local"
    elapsed_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None


# ----------------------------------------------------------------------------- worker side
def _resolve(task):
    if callable(task):
        return task
    module, _, name = task.rpartition(":")
    return getattr(importlib.import_module(module or "ti_encircle.studies.tasks"), name)


def run_spec(spec: CaseSpec, worker: str = "local") -> Outcome:
    """Run one case: ``task(config, *args)``; a TiEncircleError becomes a failed Outcome.

    Any other exception (a bug, an interrupt) propagates.
    """
    from ..errors import ConfigError

    fn = _resolve(spec.task)
    t0 = time.perf_counter()
    try:
        value = fn(spec.config, *spec.args)
    except TiEncircleError as exc:
        return Outcome(spec.key, error=str(exc), error_type=type(exc).__name__,
                       error_lines=list(exc.errors) if isinstance(exc, ConfigError) else None,
                       worker=worker, elapsed_s=time.perf_counter() - t0)
    return Outcome(spec.key, value=value, worker=worker, elapsed_s=time.perf_counter() - t0)


def run_chunk(specs: Sequence[CaseSpec]) -> list[Outcome]:
    """Run a chunk of cases one after another (on a Dask worker); one Outcome each."""
    worker = f"pid {os.getpid()}"
    try:
        from distributed import get_worker

        w = get_worker()
    except (ImportError, ValueError):
        pass
    else:
        worker = f"{w.address} (pid {os.getpid()})"
        _stop_profiler(w)
    return [run_spec(s, worker) for s in specs]


def _stop_profiler(worker) -> None:
    """Stop a Dask worker's statistical profiler (it samples the running thread's stack every
    10 ms, which made Taichi's first kernel compile about 20x slower: 400 s instead of 20 s)."""
    callbacks = getattr(worker, "periodic_callbacks", {})
    for name in ("profile", "profile-cycle"):
        pc = callbacks.get(name)
        if pc is not None and pc.is_running():
            worker.loop.add_callback(pc.stop)


# ----------------------------------------------------------------------------- chunking
def estimate_cost(cfg) -> float:
    """Estimated work of a run: steps x agents x ensemble members, plus :data:`CASE_OVERHEAD`.

    Parameters
    ----------
    cfg : ScenarioConfig
    """
    n_steps = int(round(cfg.integration.t_final / cfg.integration.dt))
    batch = cfg.ensemble.size if getattr(cfg, "ensemble", None) is not None else 1
    return float(n_steps) * (cfg.followers.count + 1) * batch + CASE_OVERHEAD


def plan_chunks(specs: Sequence[CaseSpec], n_workers: int) -> list[list[CaseSpec]]:
    """Group cases into chunks, heaviest chunk first.

    Consecutive cases are packed until a chunk's estimated cost reaches
    ``min(MAX_CHUNK_COST, total / (CHUNKS_PER_WORKER * n_workers))``: short cases travel in
    chunks (little scheduling overhead per case), a long case alone, and there are at least about
    ``CHUNKS_PER_WORKER`` chunks per worker while the cases allow it. The chunks are returned
    longest first (longest-processing-time order balances the workers).
    """
    specs = list(specs)
    if not specs:
        return []
    total = sum(s.cost for s in specs)
    target = min(MAX_CHUNK_COST, total / (CHUNKS_PER_WORKER * max(1, n_workers)))
    chunks: list[list[CaseSpec]] = []
    cur: list[CaseSpec] = []
    cost = 0.0
    for s in specs:
        if cur and cost + s.cost > target:
            chunks.append(cur)
            cur, cost = [], 0.0
        cur.append(s)
        cost += s.cost
    chunks.append(cur)
    return sorted(chunks, key=lambda c: -sum(s.cost for s in c))


# ----------------------------------------------------------------------------- executors
class Executor:
    """The interface: ``run(specs)`` yields one :class:`Outcome` per spec as the cases finish.

    An executor is a context manager; ``close()`` releases what it started. Closing the iterator
    ``run`` returned (or an exception in the loop over it) cancels the cases not yet finished.
    """

    #: Number of cases that can run at once.
    n_workers: int = 1
    #: What it is, for messages: "in-process", "LocalCluster of 2 workers", ...
    description: str = "in-process"

    def run(self, specs: Sequence[CaseSpec]) -> Iterator[Outcome]:  # pragma: no cover
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class InProcessExecutor(Executor):
    """The cases one after another in this process, in the order given."""

    def run(self, specs: Sequence[CaseSpec]) -> Iterator[Outcome]:
        for spec in specs:
            yield run_spec(spec)


def require_distributed(option: str = "--workers/--scheduler"):
    """Import ``distributed`` or raise :class:`MissingDependencyError` saying how to install it."""
    try:
        import distributed
    except ImportError:
        raise MissingDependencyError(
            f"{option} runs the cases on Dask distributed, which is not installed; "
            f"install it with {_INSTALL_HINT}, or run without {option} (in this process)") from None
    return distributed


class DaskExecutor(Executor):
    """The cases on a Dask distributed cluster.

    Parameters
    ----------
    workers : int, optional
        Start a ``LocalCluster`` of this many worker processes, one thread each (with
        :data:`WORKER_ENV`: one Taichi thread, one BLAS thread), no dashboard.
    scheduler : str, optional
        The address of an existing scheduler (``tcp://host:8786``); its workers run the cases.
    connect_timeout : float
        Seconds to wait for the scheduler and for its first worker.

    The cluster starts when the first non-empty list of cases is run, so a sweep with nothing
    left to do starts nothing.
    """

    def __init__(self, workers: Optional[int] = None, scheduler: Optional[str] = None,
                 connect_timeout: float = 60.0):
        if (workers is None) == (scheduler is None):
            raise ValueError("give exactly one of workers or scheduler")
        require_distributed()
        self.workers = workers
        self.scheduler = scheduler
        self.connect_timeout = connect_timeout
        self.client = None
        self.cluster = None
        self.n_workers = workers or 1
        self.description = (f"LocalCluster of {workers} worker process{'es' if workers != 1 else ''}"
                            if workers else f"Dask cluster at {scheduler}")

    def start(self) -> None:
        """Start the LocalCluster (or connect to the scheduler) and wait for a worker."""
        if self.client is not None:
            return
        import dask
        from distributed import Client, LocalCluster

        if self.scheduler is None:
            with dask.config.set(LOCAL_CLUSTER_CONFIG):
                self.cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True,
                    dashboard_address=None, silence_logs=logging.CRITICAL, env=dict(WORKER_ENV))
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(self.scheduler, timeout=self.connect_timeout)
            except (OSError, TimeoutError) as exc:
                raise ClusterError(
                    f"--scheduler: cannot reach a Dask scheduler at {self.scheduler} ({exc}); "
                    "start one with 'dask scheduler' and workers with 'dask worker ADDRESS'") from None
        try:
            self.client.wait_for_workers(1, timeout=self.connect_timeout)
        except TimeoutError:
            raise ClusterError(
                f"--scheduler: the scheduler at {self.scheduler} has no workers after "
                f"{self.connect_timeout:g} s; start some with 'dask worker {self.scheduler}'") from None
        self.n_workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    def run(self, specs: Sequence[CaseSpec]) -> Iterator[Outcome]:
        specs = list(specs)
        if not specs:
            return
        self.start()
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        client = self.client
        tag = uuid.uuid4().hex[:8]
        chunk_of = {}
        submitted = 0

        def submit(chunk):
            nonlocal submitted
            submitted += 1
            fut = client.submit(run_chunk, chunk, key=f"ti-encircle-{tag}-{submitted}", pure=False,
                                priority=int(min(sum(s.cost for s in chunk), 2**31 - 1)),
                                retries=0)
            chunk_of[fut.key] = chunk
            return fut

        futures = [submit(c) for c in plan_chunks(specs, self.n_workers)]
        pending = as_completed(futures)
        live = set(futures)
        try:
            for fut in pending:
                live.discard(fut)
                chunk = chunk_of.pop(fut.key)
                try:
                    outcomes = fut.result()
                except KilledWorker:
                    if len(chunk) > 1:  # find the case that kills: retry them one by one
                        for s in chunk:
                            f = submit([s])
                            live.add(f)
                            pending.add(f)
                        continue
                    yield Outcome(chunk[0].key, error=(
                        f"the worker process running this case died each time it was tried (killed, "
                        "out of memory or crashed); a rerun tries it again"),
                        error_type="WorkerDied")
                    continue
                finally:
                    fut.release()
                yield from outcomes
        finally:
            if live:
                client.cancel(list(live), force=True)

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None


# ----------------------------------------------------------------------------- command line
def add_executor_arguments(p, what: str = "cases") -> None:
    """Add ``--workers N`` and ``--scheduler ADDRESS`` (mutually exclusive) to a parser."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, metavar="N",
                   help=f"run the {what} on a local Dask cluster of N single-threaded worker "
                        "processes (needs the 'distributed' extra)")
    g.add_argument("--scheduler", metavar="ADDRESS",
                   help=f"run the {what} on an existing Dask cluster, e.g. tcp://10.0.0.1:8786 "
                        "(started with 'dask scheduler' and 'dask worker ADDRESS')")


def executor_from_args(args) -> Executor:
    """The executor ``--workers`` / ``--scheduler`` ask for; in-process without either.

    Raises
    ------
    ConfigError
        ``--workers`` below 1.
    MissingDependencyError
        Dask distributed is not installed.
    """
    from ..errors import ConfigError

    workers = getattr(args, "workers", None)
    scheduler = getattr(args, "scheduler", None)
    if workers is None and scheduler is None:
        return InProcessExecutor()
    if workers is not None and workers < 1:
        raise ConfigError([f"--workers: need at least 1 worker process, got {workers}"])
    from ..cli.bounds import check_counts

    check_counts(workers=workers)
    if scheduler is not None and not str(scheduler).strip():
        raise ConfigError(["--scheduler: empty address; give e.g. tcp://127.0.0.1:8786"])
    return DaskExecutor(workers=workers, scheduler=scheduler)
