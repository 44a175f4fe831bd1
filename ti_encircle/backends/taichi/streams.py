"""Philox-4x32-10 as Taichi ``ti.func`` helpers: the streams of :mod:`ti_encircle.core.streams` on the device.

The same rounds, key and counter words as the NumPy :func:`ti_encircle.core.streams.philox4x32`, on
u32/u64 arithmetic (32x32 -> 64 bit products). Uniforms agree bit for bit with the NumPy ones,
Gaussians (AS 241 of 32-bit uniforms) to the bit in the central branch and to rounding in the tails
(``log``, ``sqrt`` of LLVM against NumPy's; see :mod:`ti_encircle.core.streams`). Importing this module defines the helpers but compiles nothing and
calls no ``ti.init``.
"""

import taichi as ti

from ...core.streams import (CH_NOISE, CH_NOISE_SUM, N_NOISE_BLOCKS, PHILOX_M0, PHILOX_M1,
                             PHILOX_ROUNDS, PHILOX_W0, PHILOX_W1, PPND16_A, PPND16_B, PPND16_C,
                             PPND16_CONST, PPND16_D, PPND16_SPLIT, PPND16_TAIL_SHIFT,
                             UNIFORM32_SCALE, UNIFORM_SCALE)

__all__ = ["func_philox4x32", "func_uniform_pair", "func_uniform_quad", "func_ppnd16",
           "func_normal_quad", "func_link_noise", "func_receiver_noise"]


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
def func_horner(coef: ti.template(), r):
    v = ti.f64(coef[7])
    for c in ti.static(range(6, -1, -1)):
        v = v * r + ti.f64(coef[c])
    return v


@ti.func
def func_ppnd16(u):
    """Phi^-1(u), AS 241 (PPND16), Taichi: :func:`ppnd16` (to the bit in the central branch)."""
    q = u - ti.f64(0.5)
    g = 0.0
    if ti.abs(q) <= ti.f64(PPND16_SPLIT):
        r = ti.f64(PPND16_CONST) - q * q
        g = q * func_horner(PPND16_A, r) / func_horner(PPND16_B, r)
    else:
        t = ti.sqrt(-ti.log(ti.min(u, ti.f64(1.0) - u))) - ti.f64(PPND16_TAIL_SHIFT)
        g = func_horner(PPND16_C, t) / func_horner(PPND16_D, t)
        if q < 0.0:
            g = -g
    return g


@ti.func
def func_normal_quad(seed, member, step, receiver, sender, channel):
    """Four standard normal draws, Taichi: a 4-vector of f64, :func:`normal_quad` to rounding."""
    u = func_uniform_quad(seed, member, step, receiver, sender, channel)
    g = ti.Vector.zero(ti.f64, 4)
    for c in ti.static(range(4)):
        g[c] = func_ppnd16(u[c])
    return g


@ti.func
def func_noise12(seed, member, step, receiver, sender, channel0, std_p, std_v, std_a):
    out = ti.Vector.zero(ti.f64, 12)
    for blk in ti.static(range(N_NOISE_BLOCKS)):
        g = func_normal_quad(seed, member, step, receiver, sender, channel0 + blk)
        for c in ti.static(range(4)):
            s = std_p
            if ti.static(((4 * blk + c) % 6) // 2 == 1):
                s = std_v
            elif ti.static(((4 * blk + c) % 6) // 2 == 2):
                s = std_a
            out[4 * blk + c] = s * g[c]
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
