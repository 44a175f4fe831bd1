"""The maneuvering target and the rotating slots in the Taichi kernels (docs/maneuver.md).

Device helpers that the explicit and implicit kernels call behind run-time branches on the
input kind and on omega, so that a run without ``target.input`` and with ``controller.omega = 0``
executes the paper's expressions unchanged (bit for bit). The run's constants of the feature come
in one float64 ndarray ``man`` (:func:`maneuver_array`), its columns named by :data:`MAN`:

============  =========================================================================
column        quantity
============  =========================================================================
kind          the input kind (0 none, 1 harmonic, 2 piecewise; ``Problem.input_kind``)
omega         omega, rad/s (``controller.omega``)
t             not read (the kernels take the step's time as an argument); 0
n_knots       K, the rows of the knot table
bias          2 words: the harmonic input's bias (x, y), m/s^2
amp           2 words: its amplitude (x, y), m/s^2
w             its angular frequency, rad/s
phase         2 words: its phase (x, y), rad
knots         the tail, 3 K words, rows ``(t_k, ux_k, uy_k)`` (piecewise)
============  =========================================================================

(``bias, amp, w, phase`` are ``Problem.input_coef`` in order.)

A (sub-)step starting at ``t = k dt + (j - 1) (dt / n_k)`` (the fused kernels compute it, the
host writes it for the per-step kernel; both in float64 the same way, and so does the NumPy
reference). Importing this module compiles nothing.
"""

import numpy as np
import taichi as ti

from ...core.columns import Columns
from ...problem.build import COS, PHI, PSI, SIN, Problem

#: The columns of ``man`` (the module docstring); ``man[MAN.omega]`` in a kernel.
MAN = Columns("maneuver", ("kind", "omega", "t", "n_knots", ("bias", 2), ("amp", 2), "w",
                           ("phase", 2)), tail="knots")


def maneuver_array(pb: Problem) -> np.ndarray:
    """The kernels' ``man`` array of a problem (see the module docstring), float64."""
    knots = np.asarray(getattr(pb, "input_knots", np.zeros((1, 3))), dtype=np.float64).reshape(-1, 3)
    coef = np.asarray(getattr(pb, "input_coef", np.zeros(7)), dtype=np.float64).reshape(7)
    return MAN.pack(kind=float(getattr(pb, "input_kind", 0)),
                    omega=float(getattr(pb, "omega", 0.0)), t=0.0, n_knots=float(len(knots)),
                    bias=coef[0:2], amp=coef[2:4], w=coef[4], phase=coef[5:7],
                    knots=knots.ravel())


def step_time(k: int, dt: float, sub: int, sub_n: int) -> float:
    """``k dt + sub (dt / sub_n)`` (``k dt`` for ``sub_n = 0``), s: the host's copy of the
    kernels' step time, the same float64 operations."""
    return k * dt + (sub * (dt / sub_n) if sub_n > 0 else 0.0)


@ti.func
def func_target_input(man: ti.template(), t):
    """u_T(t) of the target (2) with input, a 2-vector, m/s^2: harmonic
    ``bias + amp sin(w t + phase)``, or the piecewise table held from each knot (0 before the
    first; a linear scan, the last knot with ``t_k <= t`` wins)."""
    u = ti.Vector.zero(ti.f64, 2)
    kind = ti.cast(man[MAN.kind], ti.i32)
    if kind == 1:
        w = man[MAN.w]
        for c in ti.static(range(2)):
            u[c] = man[MAN.bias + c] + man[MAN.amp + c] * ti.sin(w * t + man[MAN.phase + c])
    elif kind == 2:
        for q in range(ti.cast(man[MAN.n_knots], ti.i32)):
            if t >= man[MAN.knots + 3 * q]:
                u[0] = man[MAN.knots + 3 * q + 1]
                u[1] = man[MAN.knots + 3 * q + 2]
    return u


@ti.func
def func_phi12(x):
    """``(1 - e^(-x), x - 1 + e^(-x))`` for x >= 0: 12 terms of their series below 0.1 (where
    the closed forms cancel), the closed forms above."""
    p1 = 0.0
    p2 = 0.0
    if x < 0.1:
        term = 1.0
        for k in ti.static(range(1, 13)):
            term = term * x / k
            if ti.static(k % 2 == 1):
                p1 += term
                if ti.static(k >= 2):
                    p2 -= term
            else:
                p1 -= term
                p2 += term
    else:
        p1 = 1.0 - ti.exp(-x)
        p2 = x - p1
    return p1, p2


@ti.func
def func_hold_step(x, u, r, h):
    """The target's 6-vector after h s of the constant input u (2-vector), exactly (2)."""
    p1, p2 = func_phi12(r * h)
    out = ti.Vector.zero(ti.f64, 6)
    for c in ti.static(range(2)):
        da = x[4 + c] - u[c]
        out[c] = x[c] + x[2 + c] * h + u[c] * (h * h / 2.0) + da * (p2 / (r * r))
        out[2 + c] = x[2 + c] + u[c] * h + da * (p1 / r)
        out[4 + c] = u[c] + da * (1.0 - p1)
    return out


@ti.func
def func_sine_particular(man: ti.template(), r, t):
    """The bounded particular solution of the harmonic input's sine at t, a 6-vector:
    a level ``Im(amp G e^(i theta))`` with ``G = r / (r + i w) = (r^2 - i r w) / (r^2 + w^2)``,
    v level ``-Re(.) / w``, p level ``-Im(.) / w^2`` (0 for w = 0)."""
    w = man[MAN.w]
    out = ti.Vector.zero(ti.f64, 6)
    if w != 0.0:
        den = r * r + w * w
        g_re = r * r / den
        g_im = -r * w / den
        for c in ti.static(range(2)):
            th = w * t + man[MAN.phase + c]
            amp = man[MAN.amp + c]
            e_re = amp * (g_re * ti.cos(th) - g_im * ti.sin(th))
            e_im = amp * (g_re * ti.sin(th) + g_im * ti.cos(th))
            out[4 + c] = e_im
            out[2 + c] = -e_re / w
            out[c] = -e_im / (w * w)
    return out


@ti.func
def func_target_exact(tsrc: ti.template(), tdst: ti.template(), man: ti.template(), r, b, h, t):
    """The forced target's exact step from t to t + h (:mod:`.step`
    derives it), written over the explicit Euler step of (2) in ``tdst``: the harmonic input's
    bias held plus its sine's particular solution; the piecewise input held between knots, a
    knot strictly inside the step splitting it (a linear scan of the knots)."""
    x = ti.Vector.zero(ti.f64, 6)
    for c in ti.static(range(6)):
        x[c] = ti.cast(tsrc[b, c], ti.f64)
    kind = ti.cast(man[MAN.kind], ti.i32)
    if kind == 1:
        w = man[MAN.w]
        bias = ti.Vector([man[MAN.bias], man[MAN.bias + 1]])
        if w == 0.0:
            for c in ti.static(range(2)):
                bias[c] += man[MAN.amp + c] * ti.sin(man[MAN.phase + c])
        x = func_hold_step(x - func_sine_particular(man, r, t), bias, r, h) \
            + func_sine_particular(man, r, t + h)
    else:
        end = t + h
        tau = t
        for q in range(ti.cast(man[MAN.n_knots], ti.i32)):
            tk = man[MAN.knots + 3 * q]
            if t < tk and tk < end:
                x = func_hold_step(x, func_target_input(man, tau), r, tk - tau)
                tau = tk
        x = func_hold_step(x, func_target_input(man, tau), r, end - tau)
    for c in ti.static(range(6)):
        tdst[b, c] = x[c]


@ti.func
def func_slot_reference(leader_offset: ti.template(), man: ti.template(), b, t):
    """The leader's rotating offset (18) and its derivatives at t, ``(d, d', d'')`` as a
    6-vector: ``d = R(omega t) d0`` with ``d0 = l (cos theta0, sin theta0)``, ``d' = omega J d``,
    ``d'' = -omega^2 d``."""
    w = man[MAN.omega]
    co = ti.cos(w * t)
    si = ti.sin(w * t)
    dx = co * leader_offset[b, 0] - si * leader_offset[b, 1]
    dy = si * leader_offset[b, 0] + co * leader_offset[b, 1]
    return ti.Vector([dx, dy, -w * dy, w * dx, -w * w * dx, -w * w * dy])


@ti.func
def func_rotation_feedforward(dx, dy, w, r):
    """The feed-forward of (21) for a slot offset d, ``f = -(w^2 / r)(w J d + r d)``, m/s^2."""
    g = -(w * w / r)
    return ti.Vector([g * (-w * dy + r * dx), g * (w * dx + r * dy)])


@ti.func
def func_leader_errors_rotating(src: ti.template(), target: ti.template(),
                                leader_offset: ti.template(), man: ti.template(), b, t):
    """The leader's errors (18) against its rotating slot: ``x_0 - x_T - (d, d', d'')(t)``."""
    d = func_slot_reference(leader_offset, man, b, t)
    e = ti.Vector.zero(ti.f64, 6)
    for c in ti.static(range(6)):
        e[c] = src[b, 0, c] - target[b, c] - d[c]
    return e


@ti.func
def func_feedforward(src: ti.template(), params: ti.template(), leader_offset: ti.template(),
                     man: ti.template(), r, b, i, t):
    """The rotation's feed-forward of agent i in (21): the leader's from its exact offset
    ``d(t)``, follower i's from its estimate ``R_i (p_hat_i - phi_p,i)`` (no clock needed)."""
    w = man[MAN.omega]
    f = ti.Vector.zero(ti.f64, 2)
    if i == 0:
        d = func_slot_reference(leader_offset, man, b, t)
        f = func_rotation_feedforward(d[0], d[1], w, r)
    else:
        co = params[b, i, COS]
        si = params[b, i, SIN]
        ox = ti.cast(src[b, i, PSI], ti.f64) - ti.cast(src[b, i, PHI], ti.f64)
        oy = ti.cast(src[b, i, PSI + 1], ti.f64) - ti.cast(src[b, i, PHI + 1], ti.f64)
        f = func_rotation_feedforward(co * ox - si * oy, si * ox + co * oy, w, r)
    return f
