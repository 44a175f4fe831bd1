"""One object per scheme for the engine: its kernel, launches, arrays, compile settings, statistics.

:class:`ExplicitScheme` and :class:`ImplicitScheme` hold what differs between the schemes, so that
:class:`ti_encircle.backends.taichi.engine.Engine` has no branch on the scheme; :data:`SCHEMES` maps
``problem.scheme`` to them. :class:`RunBuffers` owns the arrays of one run.
"""

from __future__ import annotations

import contextlib

import numpy as np

from ...problem.build import NEWTON_AFTER, NEWTON_MAX, Problem
from ..contract import NewtonStats, SolverStats, StepStats
from . import layout as L
from ...features.proximity.taichi import ProximityBuffers
from ...features.target_input.taichi import M_KIND, M_OMEGA, maneuver_array
from ...features.communication.host import CommBuffers
from .observer_solve import N_WORK
from ...features.observer_components.taichi import component_buffer
from .step_push import launch_step_push, push_args, uses_push_kernel

#: Agents per parallel task of the per-step kernel (one atomic merge per block).
PER_STEP_BLOCK = 512


class RunBuffers:
    """The arrays of one run (all NumPy, float64 unless stated); the state is double-buffered
    and stored in ``dtype`` (``integration.precision``). ``work`` holds the Newton-CG work
    vectors where the scheme uses them (else a (1, 1, N_WORK) placeholder)."""

    def __init__(self, pb: Problem, dtype=np.float64, newton: bool = False):
        b, n, m, r = pb.batch, pb.n_agents, pb.n_followers, len(pb.record_steps)
        # both halves of the double buffer in one array (the fused explicit kernel picks a half
        # at run time, .double_buffer); state_a, state_b are the halves (contiguous views)
        self.state = np.empty((2,) + pb.state0.shape, dtype=dtype)  # (2, B, N, 20)
        self.state[:] = pb.state0
        # the target's (2, B, 6) stays float64 whatever ``dtype``: it has no feedback, so a
        # float32 store would lose part of every Euler increment dt v for good (its position
        # drifted 5 cm over the paper's 30 s at f32, and froze 1e4 m from the origin;
        # experiments/precision/), and its 6 numbers per member are no traffic
        self.target = np.empty((2,) + pb.target0.shape, dtype=np.float64)
        self.target[:] = pb.target0
        self.state_a, self.state_b = self.state[0], self.state[1]  # leader's unused columns: 0
        self.target_a, self.target_b = self.target[0], self.target[1]
        self.params = np.ascontiguousarray(pb.params, dtype=np.float64)
        self.leader_offset = np.ascontiguousarray(pb.leader_offset, dtype=np.float64)
        self.indptr = np.ascontiguousarray(pb.indptr, dtype=np.int32)
        self.indices = np.ascontiguousarray(pb.indices, dtype=np.int32)
        if self.indices.size == 0:  # a kernel argument must not be empty
            self.indices = np.zeros(1, dtype=np.int32)
        self.a0 = np.ascontiguousarray(pb.a0, dtype=np.float64)
        self.scal = np.zeros(L.N_SCAL)
        self.scal[L.S_R] = pb.r
        self.scal[L.S_R_SIGN] = pb.leader_r_sign
        self.scal[L.S_DT] = pb.dt
        self.scal[L.S_LIMIT] = pb.substep_limit
        self.scal[L.S_ROWSUM] = pb.row_abs_sum_max
        self.scal[L.S_TOL] = pb.settle_tol
        self.scal[L.S_IMPLICIT_TOL] = pb.implicit_tol
        self.scal[L.S_OMEGA] = pb.implicit_omega
        self.scal[L.S_LEADER_FF] = 1.0 if getattr(pb, "leader_feedforward", False) else 0.0
        self.ctrl = np.zeros(L.N_CTRL, dtype=np.int64)
        self.ctrl[L.C_N_STEPS] = pb.n_steps
        self.ctrl[L.C_REC_INTERVAL] = int(pb.record_steps[1] if len(pb.record_steps) > 1 else 1)
        self.ctrl[L.C_MAX_SUB] = pb.max_substeps
        self.ctrl[L.C_BLOCK] = PER_STEP_BLOCK
        self.ctrl[L.C_MAX_SWEEPS] = pb.implicit_max_sweeps
        self.ctrl[L.C_NEWTON_AFTER] = NEWTON_AFTER if newton else 0
        self.ctrl[L.C_NEWTON_MAX] = NEWTON_MAX
        self.ctrl[L.C_CG_MAX] = 4 * m + 100  # CG is exact after m steps in exact arithmetic
        self.work = np.zeros((b, n, N_WORK) if newton else (1, 1, N_WORK))
        self.stats = np.zeros((b, L.N_STATS))
        self.stats[:, L.ST_LAST_T] = -1.0
        self.stats[:, L.ST_LAST_L] = -1.0
        self.stats[:, L.ST_N_GUESS] = 1.0
        self.stats[:, L.ST_OMEGA] = pb.implicit_omega
        self.rec_target = np.zeros((b, r, 6))
        self.rec_agents = np.zeros((b, r, n, 6))
        self.rec_u = np.zeros((b, r, n, 2))
        self.rec_s = np.zeros((b, r, n, 2))
        self.rec_terr = np.zeros((b, r, max(m, 1)))
        self.rec_lerr = np.zeros((b, r, max(m, 1)))
        self.prox = ProximityBuffers(pb)  # issue #11: placeholders where not measured
        self.prox.set_flags(self.scal, self.stats)
        self.man = maneuver_array(pb)  # target input and rotation (.maneuver), the last argument
        self.comm = CommBuffers(pb)  # issue 13 (placeholders without a communication section)
        # output.observer_components: the kernels' last argument (.records)
        self.rec_comp = component_buffer(b, r, m, pb.observer_components)

    def args(self, src, dst, tsrc, tdst) -> tuple:
        """Kernel arguments, in the order every kernel takes them (the fused explicit kernel
        takes ``state, target`` in place of the first four: :meth:`pair_args`)."""
        return (src, dst, tsrc, tdst) + self._shared_args()

    def pair_args(self) -> tuple:
        """:meth:`args` with the double buffers ``state``, ``target`` as the first two."""
        return (self.state, self.target) + self._shared_args()

    def _shared_args(self) -> tuple:
        return (self.params, self.leader_offset, self.indptr, self.indices, self.a0, self.scal,
                self.ctrl, self.stats, self.rec_target, self.rec_agents, self.rec_u, self.rec_s,
                self.rec_terr, self.rec_lerr)

    def features_on(self) -> bool:
        """Whether the run uses a feature compiled out of the plain explicit kernels: proximity
        (and avoidance), communication, a target input, a rotating ring or the followers'
        feed-forward of the leader's input (component records are in both)."""
        return bool(self.prox.on or self.comm.on or self.comm.switch is not None  # + switching
                    or self.man[M_KIND] != 0.0
                    or self.man[M_OMEGA] != 0.0
                    or self.scal[L.S_LEADER_FF] != 0.0)  # issue 28

    def member_state(self, b: int, which: int) -> tuple[np.ndarray, np.ndarray]:
        """(state (N, 20), target (6,)) of member b in buffer ``which`` (0: a, 1: b)."""
        if which == 0:
            return self.state_a[b], self.target_a[b]
        return self.state_b[b], self.target_b[b]

    def step_stats(self) -> StepStats:
        """The per-step statistics of every member, (B,) arrays."""
        st = self.stats
        return StepStats(
            last_exceed_target=st[:, L.ST_LAST_T].astype(np.int64),
            last_exceed_leader=st[:, L.ST_LAST_L].astype(np.int64),
            peak_abs_u=st[:, L.ST_PEAK_U].copy(),
            substeps_total=st[:, L.ST_SUB_TOTAL].astype(np.int64),
            substeps_max=st[:, L.ST_SUB_MAX].astype(np.int64),
        )

    def collision_stats(self):
        """The proximity over every step (:class:`CollisionStats`), or None where not measured."""
        return self.prox.collision_stats(self.stats) if self.prox.on else None


class ExplicitScheme:
    """Explicit Euler with stability-limited sub-steps (:mod:`.explicit`): both launches, f32
    storage allowed, no solver statistics."""

    name = "explicit"
    #: What :func:`ti_encircle.backends.taichi.compile_notice.compile_notice` names while it compiles.
    notice = "explicit"
    launches = ("fused_loop", "per_step")
    precisions = ("f64", "f32")
    #: The failure message's advice on a non-finite state.
    remedy = ("The explicit scheme became unstable; use a smaller integration.dt or "
              "integration.substep_limit, or smaller gains or initial errors.")

    def buffers(self, pb: Problem, dtype) -> RunBuffers:
        return RunBuffers(pb, dtype)

    def fused_kernel(self):
        from .explicit import kernel_run_fused

        return kernel_run_fused

    def step_kernel(self, buf: RunBuffers):
        """The per-step kernel: the full one, or the plain one with its short argument list."""
        if not buf.features_on():
            from .step_plain import kernel_step_plain

            return kernel_step_plain
        if uses_push_kernel(buf):  # issue #11: proximity only, a lean instance (.step_push)
            return launch_step_push
        from .explicit import kernel_step

        return kernel_step

    def fused_args(self, buf: RunBuffers) -> tuple:
        return (buf.pair_args() + buf.prox.args() + (buf.man,) + buf.comm.args() + (buf.rec_comp,)
                + (buf.features_on(),))

    def step_args(self, buf: RunBuffers, src, dst, tsrc, tdst) -> tuple:
        """The arguments of :meth:`step_kernel` (of the full one, the last, ``full``, is a
        compile-time flag)."""
        if not buf.features_on():
            return buf.args(src, dst, tsrc, tdst) + (buf.man, buf.rec_comp)
        if uses_push_kernel(buf):  # issue #11
            return push_args(buf, src, dst, tsrc, tdst)
        return (buf.args(src, dst, tsrc, tdst) + buf.prox.args() + (buf.man,) + buf.comm.args()
                + (buf.rec_comp, True))

    def variant(self, buf: RunBuffers) -> str:
        """Which instance of the kernels a run uses: "full" (features compiled in) or "plain"."""
        return ("push" if uses_push_kernel(buf) else "full") if buf.features_on() else "plain"

    def compile_settings(self, buf: RunBuffers):
        """Taichi's defaults for the plain kernels; the full ones (:meth:`variant`) without its
        control-flow-graph optimisation, as the implicit kernel. With every stage and feature at
        one call site (:mod:`.double_buffer`) a fresh compile of both full kernels took 23 s of
        CPU without it and 134 s with it; the plain ones compile in seconds with it and run
        faster (experiments/bench/README.md, "Compile time")."""
        if not buf.features_on():
            return contextlib.nullcontext()
        from .implicit import compile_settings

        return compile_settings()

    def solver_stats(self, buf: RunBuffers) -> SolverStats | None:
        return None


class ImplicitScheme:
    """Backward Euler on the sign and sig^2 terms (:mod:`.implicit`): the fused launch only,
    float64 only, the observer solve's statistics."""

    name = "implicit"
    notice = "implicit"
    launches = ("fused_loop",)
    precisions = ("f64",)
    remedy = ExplicitScheme.remedy  # the engine's message names the explicit scheme (unchanged)

    def buffers(self, pb: Problem, dtype) -> RunBuffers:
        newton = pb.implicit_solver == "newton_cg" and pb.n_followers > 1
        return RunBuffers(pb, dtype, newton=newton)

    def fused_kernel(self):
        from .implicit import kernel_run_fused_implicit

        return kernel_run_fused_implicit

    def fused_args(self, buf: RunBuffers) -> tuple:
        return (buf.args(buf.state_a, buf.state_b, buf.target_a, buf.target_b) + (buf.work,)
                + buf.prox.args() + (buf.man,) + (buf.rec_comp,) + (buf.prox.on,))

    def variant(self, buf: RunBuffers) -> str:
        # two instances: with the proximity grid compiled in or not (the other features are
        # run-time branches in both)
        return "full" if buf.prox.on else "plain"

    def compile_settings(self, buf: RunBuffers):
        from .implicit import compile_settings

        return compile_settings()

    def solver_stats(self, buf: RunBuffers) -> SolverStats | None:
        st = buf.stats
        return SolverStats(
            sweeps_total=st[:, L.ST_SWEEPS_TOTAL].astype(np.int64),
            sweeps_max=st[:, L.ST_SWEEPS_MAX].astype(np.int64),
            unconverged_steps=st[:, L.ST_UNCONVERGED].astype(np.int64),
            unconverged_max_change=st[:, L.ST_UNCONVERGED_MAX].copy(),
            newton=NewtonStats(
                newton_total=st[:, L.ST_NEWTON_TOTAL].astype(np.int64),
                cg_total=st[:, L.ST_CG_TOTAL].astype(np.int64),
                cg_max=st[:, L.ST_CG_MAX].astype(np.int64),
                omega_final=st[:, L.ST_OMEGA].copy(),
                omega_cuts=st[:, L.ST_OMEGA_CUTS].astype(np.int64),
            ),
        )


#: ``problem.scheme`` -> its scheme object.
SCHEMES = {"explicit": ExplicitScheme(), "implicit": ImplicitScheme()}
