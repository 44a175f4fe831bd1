"""The Taichi engine: owns the run's arrays and calls the kernels of :mod:`ti_encircle.kernels`.

Taichi is initialised (CPU, f64 by default, fast-math off so that results are reproducible and
comparable with the NumPy reference) the first time an engine runs, never at import. All arrays
are NumPy arrays handed to the kernels as ``ndarray`` arguments (zero-copy on the CPU backend), so
no Taichi field or SNode tree is ever created: a process can run any number of scenarios of any
sizes with the kernels compiled once.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
from collections.abc import Callable

import numpy as np

from . import kernels as K
from .errors import SimulationError
from .problem import STATE_COLUMNS, Problem

_TI_STATE: dict = {"initialised": False, "compiled": set()}

#: Agent-steps per launch of the fused kernel (about 0.2 s of work on one core).
FUSED_CHUNK_AGENT_STEPS = 10_000_000
#: With one member, swarms of at least this many agents use one parallel launch per step.
PER_STEP_MIN_AGENTS = 4096


def ensure_taichi() -> None:
    """Initialise Taichi once per process (CPU backend, float64, no fast-math)."""
    if _TI_STATE["initialised"]:
        return
    import taichi as ti

    with contextlib.redirect_stdout(io.StringIO()):  # "[Taichi] Starting on arch=x64"
        ti.init(arch=ti.cpu, default_fp=ti.f64, default_ip=ti.i32, fast_math=False, log_level=ti.WARN)
    _TI_STATE["initialised"] = True


def choose_launch(problem: Problem, launch: str = "auto") -> str:
    """``"fused_loop"`` or ``"per_step"`` for a problem (``launch="auto"`` picks by size).

    Ensembles and swarms below :data:`PER_STEP_MIN_AGENTS` agents run many steps per launch; one
    huge swarm runs one launch per step, parallel over agents.
    """
    if launch != "auto":
        return launch
    if problem.batch == 1 and problem.n_agents >= PER_STEP_MIN_AGENTS:
        return "per_step"
    return "fused_loop"


class _Buffers:
    """The arrays of one run (all NumPy, float64 unless stated)."""

    def __init__(self, pb: Problem):
        b, n, m, r = pb.batch, pb.n_agents, pb.n_followers, len(pb.record_steps)
        self.state = np.ascontiguousarray(pb.state0, dtype=np.float64).copy()
        self.target = np.ascontiguousarray(pb.target0, dtype=np.float64).copy()
        self.params = np.ascontiguousarray(pb.params, dtype=np.float64)
        self.leader_offset = np.ascontiguousarray(pb.leader_offset, dtype=np.float64)
        self.indptr = np.ascontiguousarray(pb.indptr, dtype=np.int32)
        self.indices = np.ascontiguousarray(pb.indices, dtype=np.int32)
        if self.indices.size == 0:  # a kernel argument must not be empty
            self.indices = np.zeros(1, dtype=np.int32)
        self.a0 = np.ascontiguousarray(pb.a0, dtype=np.float64)
        self.scal = np.zeros(K.N_SCAL)
        self.scal[K.S_R] = pb.r
        self.scal[K.S_R_SIGN] = pb.leader_r_sign
        self.scal[K.S_DT] = pb.dt
        self.scal[K.S_LIMIT] = pb.substep_limit
        self.scal[K.S_ROWSUM] = pb.row_abs_sum_max
        self.scal[K.S_TOL] = pb.settle_tol
        self.ctrl = np.zeros(K.N_CTRL, dtype=np.int64)
        self.ctrl[K.C_N_STEPS] = pb.n_steps
        self.ctrl[K.C_REC_INTERVAL] = int(pb.record_steps[1] if len(pb.record_steps) > 1 else 1)
        self.ctrl[K.C_MAX_SUB] = pb.max_substeps
        self.stats = np.zeros((b, K.N_STATS))
        self.stats[:, K.ST_LAST_T] = -1.0
        self.stats[:, K.ST_LAST_L] = -1.0
        self.stats[:, K.ST_FAIL_KEY] = K.KEY_NONE
        self.rec_target = np.zeros((b, r, 6))
        self.rec_agents = np.zeros((b, r, n, 6))
        self.rec_u = np.zeros((b, r, n, 2))
        self.rec_s = np.zeros((b, r, n, 2))
        self.rec_terr = np.zeros((b, r, max(m, 1)))
        self.rec_lerr = np.zeros((b, r, max(m, 1)))
        self.zbuf = np.zeros((b, max(m, 1), 12))

    def records(self):
        return (self.rec_target, self.rec_agents, self.rec_u, self.rec_s, self.rec_terr, self.rec_lerr)


class Engine:
    """Runs :class:`~ti_encircle.problem.Problem` instances on Taichi kernels.

    Parameters
    ----------
    launch : {"auto", "fused_loop", "per_step"}
        Launch strategy (see :func:`choose_launch`).

    Attributes
    ----------
    compile_s : float
        Seconds spent compiling kernels during the last :meth:`run` (0 once they are cached).
    run_s : float
        Seconds of the last run after compilation.
    """

    def __init__(self, launch: str = "auto"):
        self.launch = launch
        self.compile_s = 0.0
        self.run_s = 0.0
        ensure_taichi()

    def _compile(self, name: str, kernel, args) -> float:
        """Compile ``kernel`` by a launch that runs no step; returns the seconds it took."""
        if name in _TI_STATE["compiled"]:
            return 0.0
        t0 = time.perf_counter()
        kernel(*args)
        _TI_STATE["compiled"].add(name)
        return time.perf_counter() - t0

    def run(self, problem: Problem, progress: Callable[[int], None] | None = None) -> dict:
        """Simulate a problem with the explicit scheme.

        Parameters
        ----------
        problem : Problem
        progress : callable, optional
            Called with the number of outer steps done, a few times a second.

        Returns
        -------
        dict
            The raw run: ``t`` (R,), ``target`` (R, 6), ``agents`` (R, N, 6), ``u`` (R, N, 2),
            ``s`` (R, N, 2), ``target_obs_error`` (R, M), ``leader_obs_error`` (R, M),
            ``final_state`` (N, 20), ``final_target`` (6,) and ``stats``; with a leading batch
            axis B on every array (and per-member lists in ``stats``) when ``problem.batch > 1``.

        Raises
        ------
        SimulationError
            If a state becomes non-finite or the sub-step rule asks for more than
            ``max_substeps`` sub-steps.
        """
        buf = _Buffers(problem)
        launch = choose_launch(problem, self.launch)
        if launch == "fused_loop":
            self._run_fused(problem, buf, progress)
        else:
            self._run_per_step(problem, buf, progress)
        _raise_on_failure(problem, buf.stats)
        return _raw_output(problem, buf)

    # -- the two launch strategies ---------------------------------------------------------
    def _fused_args(self, buf: _Buffers):
        return (
            buf.state, buf.target, buf.zbuf, buf.params, buf.leader_offset, buf.indptr,
            buf.indices, buf.a0, buf.scal, buf.ctrl, buf.stats, *buf.records(),
        )

    def _run_fused(self, pb: Problem, buf: _Buffers, progress) -> None:
        args = self._fused_args(buf)
        buf.ctrl[K.C_K_START] = buf.ctrl[K.C_K_END] = 0
        self.compile_s = self._compile("fused", K.kernel_run_fused, args)
        chunk = max(1, FUSED_CHUNK_AGENT_STEPS // (pb.n_agents * pb.batch))
        t0 = time.perf_counter()
        k = 0
        while k <= pb.n_steps:
            k_end = min(k + chunk, pb.n_steps + 1)
            buf.ctrl[K.C_K_START] = k
            buf.ctrl[K.C_K_END] = k_end
            K.kernel_run_fused(*args)
            k = k_end
            if progress is not None:
                progress(min(k, pb.n_steps))
            if np.any(buf.stats[:, K.ST_FAIL] != 0.0):
                break
        self.run_s = time.perf_counter() - t0

    def _run_per_step(self, pb: Problem, buf: _Buffers, progress) -> None:
        src, dst = buf.state, buf.state.copy()  # the leader row's unused columns stay 0 in both
        tsrc, tdst = buf.target, buf.target.copy()
        ctrl, stats = buf.ctrl, buf.stats

        def launch(a, b_, ta, tb):
            K.kernel_step(a, b_, ta, tb, buf.params, buf.leader_offset, buf.indptr, buf.indices,
                          buf.a0, buf.scal, ctrl, stats, *buf.records())

        ctrl[K.C_SUB_N] = 0
        ctrl[K.C_FIRST] = 0
        ctrl[K.C_REC_INDEX] = -1
        # compile on a copy of the state: the launch evaluates without advancing (h = 0)
        self.compile_s = self._compile("step", lambda *a: launch(src, dst, tsrc, tdst), ())
        stats[:, K.ST_PEAK_U] = 0.0
        rec_interval = int(ctrl[K.C_REC_INTERVAL])
        scale = pb.dt * pb.row_abs_sum_max / pb.substep_limit
        n_guess = 1
        last_report = time.perf_counter()
        t0 = last_report
        for k in range(pb.n_steps + 1):
            ctrl[K.C_K_START] = k
            if k % rec_interval == 0:
                ctrl[K.C_REC_INDEX] = k // rec_interval
            elif k == pb.n_steps:
                ctrl[K.C_REC_INDEX] = k // rec_interval + 1
            else:
                ctrl[K.C_REC_INDEX] = -1
            ctrl[K.C_FIRST] = 1
            stats[:, K.ST_RHO] = 0.0
            if k == pb.n_steps:  # the final state: evaluate and record, do not advance
                ctrl[K.C_SUB_N] = 0
                launch(src, dst, tsrc, tdst)
                break
            ctrl[K.C_SUB_N] = n_guess
            launch(src, dst, tsrc, tdst)
            rho = float(stats[0, K.ST_RHO])
            n_need = max(1.0, math.ceil(rho * scale)) if math.isfinite(rho) else math.inf
            if n_need > pb.max_substeps:
                K_fail(stats, K.FAIL_SUBSTEPS, k, rho * pb.row_abs_sum_max)
                break
            n_need = int(n_need)
            if n_need != n_guess:  # the guess was wrong: redo the step from the untouched src
                stats[:, K.ST_FAIL] = 0.0
                stats[:, K.ST_FAIL_KEY] = K.KEY_NONE
                ctrl[K.C_SUB_N] = n_need
                launch(src, dst, tsrc, tdst)
            stats[:, K.ST_SUB_TOTAL] += n_need
            stats[:, K.ST_SUB_MAX] = np.maximum(stats[:, K.ST_SUB_MAX], n_need)
            src, dst, tsrc, tdst = dst, src, tdst, tsrc
            ctrl[K.C_FIRST] = 0
            for _ in range(n_need - 1):
                if stats[0, K.ST_FAIL] != 0.0:
                    break
                launch(src, dst, tsrc, tdst)
                src, dst, tsrc, tdst = dst, src, tdst, tsrc
            if stats[0, K.ST_FAIL] != 0.0:
                break
            n_guess = n_need
            if progress is not None and time.perf_counter() - last_report > 0.25:
                progress(k + 1)
                last_report = time.perf_counter()
        if progress is not None:
            progress(pb.n_steps)
        buf.state, buf.target = src, tsrc
        self.run_s = time.perf_counter() - t0


def K_fail(stats: np.ndarray, code: float, k: int, rho: float) -> None:
    """Host-side twin of ``kernels.func_fail`` for the sub-step limit of the per-step path."""
    stats[:, K.ST_FAIL] = code
    stats[:, K.ST_FAIL_STEP] = k
    stats[:, K.ST_FAIL_RHO] = rho


def describe_key(key: int) -> str:
    """'leader agent v[x]' etc. for a failure key of the kernels (agent * 32 + column)."""
    agent, col = divmod(int(key), K.KEY_STRIDE)
    if agent == 0 and col >= 20:
        q = col - 20
        return f"target {('p', 'v', 'a')[q // 2]}[{'xy'[q % 2]}]"
    who = "leader" if agent == 0 else f"follower {agent}"
    return f"{who} {STATE_COLUMNS[col]}"


def _raise_on_failure(pb: Problem, stats: np.ndarray) -> None:
    for b in range(stats.shape[0]):
        code = stats[b, K.ST_FAIL]
        if code == 0.0:
            continue
        member = f" (ensemble member {b})" if stats.shape[0] > 1 else ""
        k = int(stats[b, K.ST_FAIL_STEP])
        t = k * pb.dt
        if code == K.FAIL_SUBSTEPS:
            rho = stats[b, K.ST_FAIL_RHO]
            need = rho * pb.dt / pb.substep_limit
            raise SimulationError(
                f"at t = {t:.6g} s (step {k}){member} the stability rule needs about {need:.3g} "
                f"sub-steps (stiffness 2*gain*|z|*rowsum = {rho:.3g} 1/s), more than "
                f"integration.max_substeps = {pb.max_substeps}. Use a smaller integration.dt, a "
                "larger integration.max_substeps, or smaller initial observer errors or gains."
            )
        where = describe_key(stats[b, K.ST_FAIL_KEY])
        sub = int(stats[b, K.ST_FAIL_SUB])
        raise SimulationError(
            f"non-finite state at t = {t:.6g} s (step {k}, sub-step {sub}){member}: {where}. "
            "The explicit scheme became unstable; use a smaller integration.dt or "
            "integration.substep_limit, or smaller gains or initial errors."
        )


def _raw_output(pb: Problem, buf: _Buffers) -> dict:
    m = pb.n_followers
    st = buf.stats
    stats = {
        "last_exceed_target": st[:, K.ST_LAST_T].astype(np.int64),
        "last_exceed_leader": st[:, K.ST_LAST_L].astype(np.int64),
        "peak_abs_u": st[:, K.ST_PEAK_U].copy(),
        "substeps_total": st[:, K.ST_SUB_TOTAL].astype(np.int64),
        "substeps_max": st[:, K.ST_SUB_MAX].astype(np.int64),
    }
    out = {
        "t": pb.record_steps * pb.dt,
        "target": buf.rec_target,
        "agents": buf.rec_agents,
        "u": buf.rec_u,
        "s": buf.rec_s,
        "target_obs_error": buf.rec_terr[:, :, :m],
        "leader_obs_error": buf.rec_lerr[:, :, :m],
        "final_state": buf.state,
        "final_target": buf.target,
    }
    if pb.batch == 1:
        out = {k: (v if k == "t" else v[0]) for k, v in out.items()}
        stats = {k: (float(v[0]) if k == "peak_abs_u" else int(v[0])) for k, v in stats.items()}
    out["stats"] = stats
    return out
