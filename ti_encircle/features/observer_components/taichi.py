"""Optional records of the Taichi kernels: the observers' error components (``output.observer_components``).

The kernels always take a record array ``rec_comp`` (float64, 4-D) as their last argument.
:func:`component_buffer` gives either the real array, shape (B, R, max(M, 1), 12), or a
(1, 1, 1, 1) placeholder; :func:`func_record_components` writes only into the real one (a
run-time test of its last axis, so one compiled kernel serves both and a run without the option
computes exactly what it computed before). :func:`split_components` turns the array into the
:class:`~ti_encircle.backends.contract.RawRun` fields.

Column ``6 * obs + 2 * lvl + c`` of the last axis holds, for follower i at record j, observer
``obs`` (0: the target observer (9), phi - x_T; 1: the leader observer (16), hat - x_0) at level
``lvl`` (p, v, a) and axis ``c`` (x, y): the layout of the observer columns of
:mod:`ti_encircle.problem.build`.
"""

import numpy as np

from ...problem.build import PHI, PSI
from ...backends.taichi.layout import ti  # layout turns Taichi's import banner off first

# no ``from __future__ import annotations``: Taichi reads the ti.func annotations as objects

#: Columns of the real record array: 2 observers x 3 levels x 2 axes.
N_COMPONENT_COLUMNS = 12


def component_buffer(batch: int, n_records: int, n_followers: int, on: bool) -> np.ndarray:
    """The ``rec_comp`` kernel argument: (B, R, max(M, 1), 12) zeros if ``on``, else the
    (1, 1, 1, 1) placeholder that turns the record off."""
    if not on:
        return np.zeros((1, 1, 1, 1))
    return np.zeros((batch, n_records, max(n_followers, 1), N_COMPONENT_COLUMNS))


def split_components(rec_comp: np.ndarray, n_followers: int) -> tuple:
    """``(target_obs_components, leader_obs_components)``, each (B, R, M, 3, 2) in m, m/s,
    m/s^2, from the kernels' array; ``(None, None)`` for the placeholder."""
    if rec_comp.shape[-1] != N_COMPONENT_COLUMNS:
        return None, None
    b, r = rec_comp.shape[:2]
    comp = rec_comp[:, :, :n_followers].reshape(b, r, n_followers, 2, 3, 2)
    return np.ascontiguousarray(comp[:, :, :, 0]), np.ascontiguousarray(comp[:, :, :, 1])


@ti.func
def func_record_components(state: ti.template(), target: ti.template(), rec_comp: ti.template(),
                           b, j, i):
    """Record follower ``i``'s observer errors at record ``j``: (9) phi - x_T and (16) hat - x_0,
    per level and axis, from the same ``state`` and ``target`` the norms are taken of. Does
    nothing with the placeholder array."""
    if rec_comp.shape[3] == N_COMPONENT_COLUMNS:
        for c in ti.static(range(6)):
            rec_comp[b, j, i - 1, c] = state[b, i, PHI + c] - target[b, c]
            rec_comp[b, j, i - 1, 6 + c] = state[b, i, PSI + c] - state[b, 0, c]
