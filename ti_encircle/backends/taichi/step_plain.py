"""The per-step kernel of the explicit scheme's plain instance, with the short argument list.

Taichi's Python launch path handles every ndarray argument at every launch (about 1 ms for the
38 of :func:`~.explicit.kernel_step`, profiled), serial work in each step of the per-step launch.
Runs without proximity, communication, a target input or a rotating ring (``RunBuffers.
features_on`` false) use none of the feature arrays, so they launch :func:`kernel_step_plain`,
which takes the 20 arrays a plain step reads and runs the same body
(:func:`~.explicit.func_step_blocks` with ``full`` False: the feature code is not compiled, so
the arrays it would read are never touched; ``man`` stands in for them). Importing this module
compiles nothing.
"""

import taichi as ti

from .explicit import func_step_blocks
from .layout import f64_1, f64_2, f64_3, f64_4, i32_1, i64_1, state_2, state_3


@ti.kernel
def kernel_step_plain(
    src: state_3, dst: state_3, tsrc: state_2, tdst: state_2,
    params: f64_3, leader_offset: f64_2, indptr: i32_1, indices: i32_1, a0: f64_1,
    scal: f64_1, ctrl: i64_1, stats: f64_2,
    rec_target: f64_3, rec_agents: f64_4, rec_u: f64_4, rec_s: f64_4, rec_terr: f64_3, rec_lerr: f64_3,
    man: f64_1, rec_comp: f64_4,
):
    """:func:`~.explicit.kernel_step` of the plain instance (the same results, bit for bit)."""
    func_step_blocks(src, dst, tsrc, tdst, params, leader_offset, indptr, indices, a0, scal, ctrl,
                     stats, rec_target, rec_agents, rec_u, rec_s, rec_terr, rec_lerr, man, man,
                     man, man, man, 0, rec_comp, False)
