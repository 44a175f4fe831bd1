"""The aranda2021 law's Taichi stage (docs/laws.md, "aranda2021"): ``substep_start`` (fused
launch) or, from the host hooks ``before_step`` / ``before_substep``, the kernel
:func:`kernel_pattern_sums` (per-step launch) compute the sums P, P-perp (8) of member b's
state once per (sub-)step, with the same serial sum; ``control_law`` gives agent i the
velocity v* of (17) with s R(alpha) of (9), (11) and tracks it through the actuator of (1).
Its pack: ``ar_prm`` (:data:`.spec.PRM`), ``ar_d`` (B N, 2) every member's pattern c_iN (row
b N + i), ``ar_pp`` (B, 5): P, P-perp and the target's position of the state being stepped, and
the member's constant c_s. Importing this module compiles
nothing.
"""

import numpy as np

from ...backends.taichi.layout import f64_1, f64_2, state_2, state_3, ti
from ...backends.taichi.stage import TaichiStage
from ...problem.build import INTEGRAL
from .pattern import pattern_constant, slot_offsets
from .spec import PRM

__all__ = ["Stage", "kernel_pattern_sums"]


@ti.func
def func_pattern_sums(state: ti.template(), target: ti.template(), ar_d: ti.template(),
                      ar_prm: ti.template(), ar_pp: ti.template(), b):
    """P and P-perp (8) of member b's state, over the n = N + 1 elements (the target's c = 0),
    as ``2 n sum_i q~_i . c_i - 2 (sum q~) . (sum c)`` with q~ = q - q_N; stored with the
    target's position in ``ar_pp[b]``. The agents are summed in turn, in both launches."""
    tx = ti.cast(target[b, 0], ti.f64)
    ty = ti.cast(target[b, 1], ti.f64)
    p = 0.0
    pp = 0.0
    sqx = 0.0
    sqy = 0.0
    scx = 0.0
    scy = 0.0
    for i in range(state.shape[1]):  # serial: the member's agents in turn
        qx = ti.cast(state[b, i, 0], ti.f64) - tx
        qy = ti.cast(state[b, i, 1], ti.f64) - ty
        dx = ar_d[b * state.shape[1] + i, 0]
        dy = ar_d[b * state.shape[1] + i, 1]
        p += qx * dx + qy * dy
        pp += qy * dx - qx * dy
        sqx += qx
        sqy += qy
        scx += dx
        scy += dy
    ne = ar_prm[PRM.n_el]
    ar_pp[b, 0] = 2.0 * ne * p - 2.0 * (sqx * scx + sqy * scy)
    ar_pp[b, 1] = 2.0 * ne * pp - 2.0 * (sqy * scx - sqx * scy)
    ar_pp[b, 2] = tx
    ar_pp[b, 3] = ty


@ti.func
def func_aranda_substep_start(pk: ti.template(), state: ti.template(), target: ti.template(),
                              stats: ti.template(), b, k, first, measured):
    """The fused launch: the sums (8) of member b's state before each (sub-)step's pass.
    Returns ``measured`` unchanged."""
    func_pattern_sums(state, target, pk.ar_d, pk.ar_prm, pk.ar_pp, b)
    return measured


@ti.kernel
def kernel_pattern_sums(state: state_3, target: state_2, ar_d: f64_2, ar_prm: f64_1,
                        ar_pp: f64_2):
    """The per-step launch: the sums (8) of every member's state, parallel over members."""
    for b in range(state.shape[0]):
        func_pattern_sums(state, target, ar_d, ar_prm, ar_pp, b)


@ti.func
def func_aranda_control_law(pk: ti.template(), src: ti.template(), params: ti.template(), b, i,
                            e, c: ti.template(), r, sigma, x_own):
    """Coordinate c of agent i's input, m/s^2: the velocity of (17),
    ``v*_c = Kc (q_N - q_i + s R(alpha) c_iN)_c`` with ``s R(alpha) c = (M(P, P-perp) (c + tan(
    Delta alpha) A c)) / c_s`` (M = [[P, -P-perp], [P-perp, P]]: s_o R(alpha_o) of (9), (11);
    the tan term is Controller 2's), tracked through the actuator of (1):
    ``u_c = a_c + (ka / r) (kv (v*_c - v_c) - a_c)``. Returns (u_c, s_c, w_c, I_c) as the core's
    law does: the integral of (20) unused (rate 0), s_c = e_a + I_c. ``x_own``: agent i's own
    (p, v, a; x, y) as it measures them (the true state unless ``vehicle.state_noise``); the sums
    (8) are of the true positions."""
    p = pk.ar_pp[b, 0]
    pp = pk.ar_pp[b, 1]
    tan_da = pk.ar_prm[PRM.tan_da]
    cs = pk.ar_pp[b, 4]
    row = b * src.shape[1] + i
    dx = pk.ar_d[row, 0]
    dy = pk.ar_d[row, 1]
    ex = dx - tan_da * dy
    ey = dy + tan_da * dx
    sr = (p * ex - pp * ey) / cs
    if ti.static(c == 1):
        sr = (pp * ex + p * ey) / cs
    q = x_own[c]  # the agent's own p, v, a as it reads them (measured: vehicle.state_noise)
    v = x_own[2 + c]
    a = x_own[4 + c]
    v_star = pk.ar_prm[PRM.kc] * (pk.ar_pp[b, 2 + c] - q + sr)
    u_c = a + (pk.ar_prm[PRM.ka] / r) * (pk.ar_prm[PRM.kv] * (v_star - v) - a)
    integral = src[b, i, INTEGRAL + c]
    return u_c, e[4 + c] + integral, 0.0, integral


class Stage(TaichiStage):
    name = "aranda_law"

    @classmethod
    def members(cls, launch: str) -> dict:
        return dict(ar_prm=f64_1, ar_d=f64_2, ar_pp=f64_2)

    def __init__(self, pb, buf, launch):
        super().__init__(pb, buf, launch)
        d = [slot_offsets(pb, b) for b in range(pb.batch)]
        self.d = np.ascontiguousarray(np.concatenate(d))
        self.n = d[0].shape[0]
        self.prm = pb.features["aranda_law"].params(pattern_constant(d[0]), self.n)
        self.pp = np.zeros((pb.batch, 5))
        self.pp[:, 4] = [pattern_constant(db) for db in d]

    def values(self) -> dict:
        return dict(ar_prm=self.prm, ar_d=self.d, ar_pp=self.pp)

    def _sums(self, src, tsrc) -> None:  # per-step launch: the sums on the device, in place
        kernel_pattern_sums(src, tsrc, self.d, self.prm, self.pp)

    def before_step(self, k, buf, which, src, tsrc) -> bool:
        if self.launch == "per_step":
            self._sums(src, tsrc)
        return False

    def before_substep(self, buf, src, tsrc) -> None:
        if self.launch == "per_step":
            self._sums(src, tsrc)

    substep_start = func_aranda_substep_start
    control_law = func_aranda_control_law
