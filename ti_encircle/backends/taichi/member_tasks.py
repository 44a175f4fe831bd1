"""How the kernels that are parallel over ensemble members cut the members into tasks.

The fused explicit loop, the implicit scheme's member kernel and the sampled scheme's fused loop
run one member's whole time loop in one iteration of their outermost, parallel loop. One member a
task (``block_dim = 1``, :func:`.engine.ensure_taichi`) put neighbouring members on different
cores at the same time, and neighbouring members' rows of the state, target and stats arrays
share cache lines, which both cores then wrote at every step (false sharing: two threads ran
1,024 paper members no faster than one). These kernels loop over at most :data:`MEMBER_TASKS`
tasks of contiguous members instead (one member a task below that many members), so that only the
members at a task's ends share a line with another task. Which thread runs a member changes
nothing in its numbers.

Importing this module defines the helpers but compiles nothing and calls no ``ti.init``.
"""

import taichi as ti

__all__ = ["MEMBER_TASKS", "func_member_tasks", "func_member_range"]

#: The most tasks a member-parallel loop hands its thread pool.
MEMBER_TASKS = 32


@ti.func
def func_member_size(n_mem):
    return (n_mem + MEMBER_TASKS - 1) // MEMBER_TASKS


@ti.func
def func_member_tasks(n_mem):
    """The number of tasks for ``n_mem`` members (the outermost loop's range)."""
    size = func_member_size(n_mem)
    return (n_mem + size - 1) // size


@ti.func
def func_member_range(n_mem, task):
    """The members ``lo <= b < hi`` of task ``task``."""
    size = func_member_size(n_mem)
    return task * size, ti.min(n_mem, (task + 1) * size)
