"""The per-step kernel of runs whose only feature is proximity (and the push), issue #11.

The full instance of :func:`~.explicit.kernel_step` compiles in every feature (communication,
the target's input, the rotating ring, the push) and is compiled without Taichi's
control-flow-graph optimisation (``ExplicitScheme.compile_settings``: the full kernels' compile
time). Measured at 10^5 followers (the bench's ring case, per-step launch, one thread, CPU
time, the machine shared): that instance's step costs 2.3 to 2.5 times the plain instance's,
also with every feature hook removed from its body, so the cost is the compile setting, not the
hooks. A run with proximity and no other feature (:func:`uses_push_kernel`) launches
:func:`kernel_step_push` instead: the same body (:func:`~.explicit.func_step_blocks` with
``full`` True, so the push of (21) and the held integral of (20) are compiled in exactly as in
the full instance, bit for bit), communication switched off at compile time (``comm_on`` = 0),
a short argument list, compiled with the optimisation on (:func:`launch_step_push`; the
communication code is folded away, so it compiles in seconds, like the plain instance).

Importing this module compiles nothing and does not call ``ti.init``.
"""

import taichi as ti

from .cfg_setting import cfg_optimization
from .explicit import func_step_blocks
from .layout import f64_1, f64_2, f64_3, f64_4, i32_1, i64_1, state_2, state_3
from ...features.target_input.taichi import M_KIND, M_OMEGA
from ...features.proximity.grid import i32_2

__all__ = ["kernel_step_push", "launch_step_push", "push_args", "uses_push_kernel",
           "prefers_per_step", "PROXIMITY_PER_STEP_MIN_AGENTS"]

#: ``integration.launch: auto`` runs one swarm (no ensemble) with proximity and no other feature
#: from this many agents on in the per-step launch (with this kernel and the grid's parallel
#: passes), below :data:`ti_encircle.backends.taichi.engine.PER_STEP_MIN_AGENTS`. Measured (the bench's ring
#: case, avoidance, the machine shared, 2026-12-15): 8.8 ms/step fused against 13.0 per-step at
#: 10^4 followers, 226 against 53 at 10^5 (the fused loop runs the full instance, compiled
#: without the optimisation, and its grid serially on one core); between them not measured.
PROXIMITY_PER_STEP_MIN_AGENTS = 50_000


@ti.kernel
def kernel_step_push(
    src: state_3, dst: state_3, tsrc: state_2, tdst: state_2,
    params: f64_3, leader_offset: f64_2, indptr: i32_1, indices: i32_1, a0: f64_1,
    scal: f64_1, ctrl: i64_1, stats: f64_2,
    rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4, rec_terr: f64_3, rec_lerr: f64_3,
    acc: f64_3, man: f64_1, held: f64_3, noise: f64_3, deliv: i32_2, rec_comp: f64_4,
):
    """:func:`~.explicit.kernel_step` of a run with proximity only (the same results, bit for
    bit); ``acc`` (B, N, 2) is the push, m/s^2; ``held``, ``noise``, ``deliv`` are the
    communication placeholders (never read: ``comm_on`` is 0)."""
    func_step_blocks(src, dst, tsrc, tdst, params, leader_offset, indptr, indices, a0, scal, ctrl,
                     stats, rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr, acc, man,
                     held, noise, deliv, 0, rec_comp, True)


def uses_push_kernel(buf) -> bool:
    """Whether a run's per-step launch takes :func:`kernel_step_push`: proximity measured, no
    communication (nor switching graphs, issue #13), no target input, no rotating ring."""
    return bool(buf.prox.on and not buf.comm.on and getattr(buf.comm, "switch", None) is None
                and buf.man[M_KIND] == 0.0 and buf.man[M_OMEGA] == 0.0)


def prefers_per_step(problem) -> bool:
    """Whether ``launch: auto`` takes the per-step launch for a problem because of its proximity
    (:data:`PROXIMITY_PER_STEP_MIN_AGENTS`); the explicit scheme only (the engine checks)."""
    return bool(problem.proximity is not None and problem.batch == 1 and problem.comm is None
                and problem.input_kind == 0 and problem.omega == 0.0
                and problem.n_agents >= PROXIMITY_PER_STEP_MIN_AGENTS)


def push_args(buf, src, dst, tsrc, tdst) -> tuple:
    """The arguments of :func:`kernel_step_push` for one (sub-)step from ``src`` to ``dst``."""
    comm = buf.comm
    return buf.args(src, dst, tsrc, tdst) + (buf.prox.ws["acc"], buf.man, comm.held, comm.noise,
                                             comm.deliv, buf.rec_comp)


def launch_step_push(*args) -> None:
    """Launch :func:`kernel_step_push`, compiling it (on its first launch) with Taichi's
    control-flow-graph optimisation on, whatever the engine's compile settings."""
    with cfg_optimization(True):
        kernel_step_push(*args)
