"""Philox-4x32-10 as Taichi ``ti.func`` helpers: the streams of :mod:`ti_encircle.core.streams` on the device.

The same rounds, key and counter words as the NumPy :func:`ti_encircle.core.streams.philox4x32`, on
u32/u64 arithmetic (32x32 -> 64 bit products). Uniforms agree bit for bit with the NumPy ones,
Gaussians (the ziggurat of :mod:`ti_encircle.core.ziggurat`) to the bit on its fast path and to
rounding on its slow path (``exp``, ``log`` of LLVM against NumPy's). The ziggurat's tables are
one Taichi field made from the NumPy arrays after each ``ti.init`` (:func:`install_tables`, called
by the engine's initialisation). Importing this module defines the helpers but compiles nothing
and calls no ``ti.init``.
"""

import numpy as np
import taichi as ti

from ...core.streams import (CH_NOISE, CH_NOISE_SUM, N_NOISE_BLOCKS, PHILOX_M0, PHILOX_M1,
                             PHILOX_ROUNDS, PHILOX_W0, PHILOX_W1, UNIFORM32_SCALE, UNIFORM_SCALE)
from ...core.ziggurat import (UNIFORM23_SCALE, UNIFORM31_SCALE, ZIG_LAYERS, ZIG_MAX_ATTEMPTS,
                              ZIG_R, ZIG_RATIO, ZIG_RETRY, ZIG_X)

__all__ = ["func_philox4x32", "func_uniform_pair", "func_uniform_quad", "func_normals12",
           "func_link_noise", "func_receiver_noise", "install_tables"]

#: The ziggurat's tables on the device: row 0 the edges X (257), row 1 the bounds X[i+1] / X[i]
#: (256, then 0). Made by :func:`install_tables` after each ``ti.init`` (which frees every field).
_TABLES: list = []


def install_tables() -> None:
    """Make the ziggurat's table field for the Taichi runtime just initialised (one SNode tree)."""
    tab = np.zeros((2, ZIG_LAYERS + 1))
    tab[0] = ZIG_X
    tab[1, :ZIG_LAYERS] = ZIG_RATIO
    field = ti.field(ti.f64, shape=tab.shape)
    field.from_numpy(tab)
    _TABLES[:] = [field]


def _table():
    if not _TABLES:
        raise RuntimeError("the ziggurat's tables are made by ensure_taichi(): initialise Taichi "
                           "through ti_encircle.backends.taichi.engine.ensure_taichi")
    return _TABLES[0]


@ti.func
def func_philox4x32(c0, c1, c2, c3, k0, k1):
    """Philox-4x32-10, Taichi: the same rounds as :func:`philox4x32`.

    Arguments are whole numbers (any integer type; only their low 32 bits count). Returns a
    ``ti.Vector`` of 4 u32.
    """
    x0 = ti.cast(c0, ti.u32)
    x1 = ti.cast(c1, ti.u32)
    x2 = ti.cast(c2, ti.u32)
    x3 = ti.cast(c3, ti.u32)
    key0 = ti.cast(k0, ti.u32)
    key1 = ti.cast(k1, ti.u32)
    m0 = ti.cast(ti.u32(PHILOX_M0), ti.u64)
    m1 = ti.cast(ti.u32(PHILOX_M1), ti.u64)
    for r in ti.static(range(PHILOX_ROUNDS)):
        if ti.static(r > 0):
            key0 = key0 + ti.u32(PHILOX_W0)  # u32 arithmetic wraps mod 2^32
            key1 = key1 + ti.u32(PHILOX_W1)
        p0 = ti.cast(x0, ti.u64) * m0
        p1 = ti.cast(x2, ti.u64) * m1
        hi0 = ti.cast(p0 >> ti.u64(32), ti.u32)
        lo0 = ti.cast(p0 & ti.u64(0xFFFFFFFF), ti.u32)
        hi1 = ti.cast(p1 >> ti.u64(32), ti.u32)
        lo1 = ti.cast(p1 & ti.u64(0xFFFFFFFF), ti.u32)
        n0 = hi1 ^ x1 ^ key0
        n2 = hi0 ^ x3 ^ key1
        x0 = n0
        x1 = lo1
        x2 = n2
        x3 = lo0
    return ti.Vector([x0, x1, x2, x3], dt=ti.u32)


@ti.func
def func_u52(wa, wb):
    k = (ti.cast(wa >> ti.u32(6), ti.u64) << ti.u64(26)) | ti.cast(wb >> ti.u32(6), ti.u64)
    return (ti.cast(k, ti.f64) + ti.f64(0.5)) * ti.f64(UNIFORM_SCALE)


@ti.func
def func_uniform_pair(seed, member, step, receiver, sender, channel):
    """Two uniforms in (0, 1), Taichi: a 2-vector of f64 equal bit for bit to :func:`uniform_pair`."""
    w = func_philox4x32(step, receiver, sender, channel, seed, member)
    return ti.Vector([func_u52(w[0], w[1]), func_u52(w[2], w[3])], dt=ti.f64)


@ti.func
def func_uniform_quad(seed, member, step, receiver, sender, channel):
    """Four 32-bit uniforms in (0, 1), Taichi: a 4-vector of f64 equal bit for bit to
    :func:`uniform_quad`."""
    w = func_philox4x32(step, receiver, sender, channel, seed, member)
    u = ti.Vector.zero(ti.f64, 4)
    for c in ti.static(range(4)):
        u[c] = (ti.cast(w[c], ti.f64) + ti.f64(0.5)) * ti.f64(UNIFORM32_SCALE)
    return u


@ti.func
def func_zig_point(wu, wl, tab: ti.template()):
    """A ziggurat point from a uniform's word and a word whose low 8 bits are its layer:
    (u in (-1, 1), layer, x = u X[layer]) (:func:`ti_encircle.core.ziggurat.zig_point`)."""
    u = (ti.cast(wu, ti.f64) + ti.f64(0.5)) * ti.f64(UNIFORM31_SCALE) - ti.f64(1.0)
    lay = ti.cast(wl & ti.u32(0xFF), ti.i32)
    return u, lay, u * tab[0, lay]


@ti.func
def func_zig_word_point(w, tab: ti.template()):
    """A ziggurat point from one 32-bit word: its low 8 bits the layer, its high 24 the uniform
    (:func:`ti_encircle.core.ziggurat.zig_word_point`: the first point of a draw)."""
    u = (ti.cast(w >> ti.u32(8), ti.f64) + ti.f64(0.5)) * ti.f64(UNIFORM23_SCALE) - ti.f64(1.0)
    lay = ti.cast(w & ti.u32(0xFF), ti.i32)
    return u, lay, u * tab[0, lay]


@ti.func
def func_zig_slow(x0, u0, lay0, seed, member, step, receiver, sender, ch):
    """The slow path of one draw (:func:`ti_encircle.core.ziggurat.zig_slow`): attempt a takes
    the block of channel ``ZIG_RETRY + 32 a + ch`` (ch = channel0 + its column)."""
    tab = ti.static(_table())
    x, u, lay = x0, u0, lay0
    out = x0
    tail = ti.select(lay0 == 0, 1, 0)
    done = 0
    a = 0
    while done == 0 and a < ZIG_MAX_ATTEMPTS:
        w = func_philox4x32(step, receiver, sender, ZIG_RETRY + 32 * a + ch, seed, member)
        v1 = (ti.cast(w[2], ti.f64) + ti.f64(0.5)) * ti.f64(UNIFORM32_SCALE)
        v2 = (ti.cast(w[3], ti.f64) + ti.f64(0.5)) * ti.f64(UNIFORM32_SCALE)
        if a > 0 and tail == 0:  # a new point
            u, lay, x = func_zig_point(w[0], w[1], tab)
            if ti.abs(u) < tab[1, lay]:
                out = x
                done = 1
            elif lay == 0:
                tail = 1
        if done == 0:
            if tail == 1:  # Marsaglia's tail beyond R
                xt = -ti.log(v1) / ti.f64(ZIG_R)
                if -2.0 * ti.log(v2) >= xt * xt:
                    out = ti.select(u < 0.0, -(ti.f64(ZIG_R) + xt), ti.f64(ZIG_R) + xt)
                    done = 1
            else:  # the wedge of layer lay
                xi = tab[0, lay]
                xn = tab[0, lay + 1]
                f0 = ti.exp(-0.5 * (xi * xi - x * x))
                f1 = ti.exp(-0.5 * (xn * xn - x * x))
                if f1 + v1 * (f0 - f1) < 1.0:
                    out = x
                    done = 1
        a += 1
    if done == 0:  # never in practice: the last point
        out = x
    return out


@ti.func
def func_normals12(seed, member, step, receiver, sender, channel0):
    """12 standard normal draws of one counter, Taichi: :func:`ti_encircle.core.streams.normals12`
    (to the bit on the ziggurat's fast path). Returns a 12-vector of f64."""
    tab = ti.static(_table())
    g = ti.Vector.zero(ti.f64, 12)
    us = ti.Vector.zero(ti.f64, 12)
    lays = ti.Vector.zero(ti.i32, 12)
    slow = 0
    for blk in ti.static(range(N_NOISE_BLOCKS)):
        w = func_philox4x32(step, receiver, sender, channel0 + blk, seed, member)
        for c in ti.static(range(4)):
            u, lay, x = func_zig_word_point(w[c], tab)
            g[4 * blk + c] = x
            us[4 * blk + c] = u
            lays[4 * blk + c] = lay
            if not ti.abs(u) < tab[1, lay]:
                slow |= 1 << (4 * blk + c)
    if slow != 0:
        for c in range(12):  # a run-time loop: one copy of the slow path
            if (slow >> c) & 1 == 1:
                g[c] = func_zig_slow(g[c], us[c], lays[c], seed, member, step, receiver, sender,
                                     channel0 + c)
    return g


@ti.func
def func_noise12(seed, member, step, receiver, sender, channel0, std_p, std_v, std_a):
    g = func_normals12(seed, member, step, receiver, sender, channel0)
    out = ti.Vector.zero(ti.f64, 12)
    for c in ti.static(range(12)):
        s = std_p
        if ti.static((c % 6) // 2 == 1):
            s = std_v
        elif ti.static((c % 6) // 2 == 2):
            s = std_a
        out[c] = s * g[c]
    return out


@ti.func
def func_link_noise(seed, member, step, receiver, sender, std_p, std_v, std_a):
    """Noise on the 12 broadcast columns of one link at one step, Taichi (:func:`link_noise`).

    ``std_p``, ``std_v``, ``std_a`` in m, m/s, m/s^2. Returns a 12-vector of f64.
    """
    return func_noise12(seed, member, step, receiver, sender, CH_NOISE, std_p, std_v, std_a)


@ti.func
def func_receiver_noise(seed, member, step, receiver, std_p, std_v, std_a):
    """The summed noise of receiver's links per unit weight, Taichi (:func:`receiver_noise`):
    a 12-vector of f64 the caller scales by ``sqrt(sum_j a_ij^2)``."""
    return func_noise12(seed, member, step, receiver, 0, CH_NOISE_SUM, std_p, std_v, std_a)
