"""Kernel argument types and the layouts of the engine's small per-run arrays.

Every array comes into a kernel as an argument (NumPy arrays or ``ti.ndarray``), so one compiled
kernel serves every scenario of a process, whatever its size, and no SNode tree is ever allocated.
The state columns are those of :mod:`ti_encircle.problem.build`. Importing this module imports Taichi
(without its banner) but never calls ``ti.init``.
"""

import os

# Taichi prints a banner on import; a CLI's output is ours (set before taichi is first imported).
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

import taichi as ti  # noqa: E402

f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
f64_3 = ti.types.ndarray(dtype=ti.f64, ndim=3)
f64_4 = ti.types.ndarray(dtype=ti.f64, ndim=4)
i32_1 = ti.types.ndarray(dtype=ti.i32, ndim=1)
#: The state and target buffers of the explicit kernels: float64 or float32 (``integration.precision``;
#: Taichi compiles one instance per dtype). Arithmetic is float64 either way.
state_4 = ti.types.ndarray(ndim=4)  # (2, B, N, 20): both halves of a double buffer
state_3 = ti.types.ndarray(ndim=3)
state_2 = ti.types.ndarray(ndim=2)
i64_1 = ti.types.ndarray(dtype=ti.i64, ndim=1)

# ``scal`` (float64): the run's constants.
S_R, S_R_SIGN, S_DT, S_LIMIT, S_ROWSUM, S_TOL, S_IMPLICIT_TOL, S_OMEGA = 0, 1, 2, 3, 4, 5, 6, 7
S_TIME = 8  # the per-step launch: the (sub-)step's start time, s, written by the engine
N_SCAL = 9  # (the features' switches and constants are in their own packs: features/<name>/)
# ``ctrl`` (int64): the step window and recording of one launch.
C_K_START, C_K_END, C_N_STEPS, C_REC_INTERVAL, C_MAX_SUB = 0, 1, 2, 3, 4
C_SUB_N, C_FIRST, C_BLOCK = 5, 6, 8  # used by kernel_step only (7: unused)
C_MAX_SWEEPS, C_NEWTON_AFTER, C_NEWTON_MAX, C_CG_MAX = 9, 10, 11, 12  # implicit scheme
N_CTRL = 13
# ``stats`` (B, N_STATS) float64, per ensemble member.
ST_LAST_T, ST_LAST_L, ST_PEAK_U, ST_SUB_TOTAL, ST_SUB_MAX = 0, 1, 2, 3, 4
ST_FAIL, ST_FAIL_STEP, ST_FAIL_SUB, ST_FAIL_RHO = 5, 6, 7, 8
ST_RHO, ST_MAX_ET2, ST_MAX_EL2, ST_BAD = 9, 10, 11, 12  # results of one pass (kernel_step)
ST_PARITY, ST_N_GUESS = 13, 14  # fused loop: which buffer holds the state, last sub-step count
ST_SWEEPS_TOTAL, ST_SWEEPS_MAX, ST_UNCONVERGED, ST_UNCONVERGED_MAX = 15, 16, 17, 18  # implicit
ST_OMEGA, ST_OMEGA_CUTS, ST_NEWTON_TOTAL, ST_CG_TOTAL, ST_CG_MAX = 19, 20, 21, 22, 23  # implicit
# proximity over every step (issue #11, :mod:`.collisions`): closest pair (d, i, j, step k),
# steps with a collision, the most colliding pairs at one step, the first such step
ST_PX_MIN_D, ST_PX_I, ST_PX_J, ST_PX_K, ST_PX_STEPS, ST_PX_MAX, ST_PX_FIRST = range(24, 31)
N_STATS = 31
FAIL_NONFINITE, FAIL_SUBSTEPS = 1.0, 2.0
#: Magnitude above which a state entry counts as overflowed (the finiteness check sums a row).
OVERFLOW = 1.0e300
