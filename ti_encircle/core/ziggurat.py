"""Standard normal draws by the ziggurat method from counter-based 32-bit words (NumPy).

The noise of a link carries 12 Gaussians a step, and a follower without loss one summed draw of
12 (docs/communication.md, "Random streams"); at 100 followers the inverse normal distribution
function used before (Wichura's AS 241) cost about as much as the rest of the step. The ziggurat
(Marsaglia and Tsang, "The ziggurat method for generating random variables", J. Stat. Softw. 5,
2000), in the form of Doornik ("An improved ziggurat method to generate normal random samples",
2005: the layer chosen by bits independent of the uniform), gives an exact standard normal draw
with one table look-up, one comparison and one multiplication in about 98.5 % of the draws.

The density ``f(x) = exp(-x^2 / 2)`` is covered by ``ZIG_LAYERS`` = 256 layers of equal area
``ZIG_V`` (the bottom one a rectangle up to ``ZIG_R`` plus the tail beyond it), with right edges
``ZIG_X[0] = V / f(R) > ZIG_X[1] = R > ... > ZIG_X[256] = 0``. One draw:

1. a point: a layer ``i`` in 0 .. 255 from the low 8 bits of a 32-bit word w and
   ``u = (m + 1/2) 2^-23 - 1`` in (-1, 1) from its high 24 bits m (the first point; the slow
   path's new points take ``u = (w + 1/2) 2^-31 - 1`` of a whole word and the layer from another
   word); ``x = u ZIG_X[i]``;
2. if ``|u| < ZIG_X[i + 1] / ZIG_X[i]`` the point lies in the layer's rectangle under the curve:
   the draw is x (the fast path);
3. otherwise, in layer 0, a draw from the tail beyond R (Marsaglia's method: ``xt = -ln(v1) / R``,
   accepted when ``-2 ln(v2) >= xt^2``, repeated with new v1, v2 otherwise): ``sign(u) (R + xt)``;
   in another layer, x is accepted when a uniform height in the layer's wedge lies under the
   curve, ``f1 + v1 (f0 - f1) < 1`` with ``f0 = exp(-(X_i^2 - x^2) / 2)`` and
   ``f1 = exp(-(X_{i+1}^2 - x^2) / 2)``; if it is rejected a new point is drawn (step 1).

Counter words (:mod:`ti_encircle.core.streams`): the 12 Gaussians of one counter take three
Philox blocks, channels ``ch0 + b`` (b = 0..2: the words of Gaussians 4b .. 4b + 3, each word
its draw's layer and uniform, as NumPy's single-precision ziggurat splits a word). Until
2026-12-24 a fourth block gave the layers and the uniforms had 32 bits; a quarter of the noise's
Philox work for 8 bits of a uniform that is then scaled by a layer's width. A draw that leaves the
fast path takes attempt a = 0, 1, ... the block of channel ``ZIG_RETRY + 32 a + ch0 + c`` (c its
column): its words 2 and 3 are the attempt's v1, v2, and for a >= 1 its words 0 and 1 the new
point (u, layer). The tail keeps its sign and loops on the next attempts' (v1, v2). A draw that
needs more than ``ZIG_MAX_ATTEMPTS`` attempts (a probability below 1e-60) keeps its last point.

The fast path is one multiplication of the same float64 numbers on both backends and agrees to
the bit; the slow path takes ``exp`` and ``log`` from each side's maths library and agrees to
rounding (an accept/reject decision could only differ where a rounding error straddles its
threshold). The tables are computed once here, and the Taichi side reads the same arrays
(:mod:`ti_encircle.backends.taichi.streams`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ZIG_LAYERS", "ZIG_R", "ZIG_V", "ZIG_X", "ZIG_RATIO", "ZIG_RETRY", "ZIG_MAX_ATTEMPTS",
           "UNIFORM31_SCALE", "UNIFORM23_SCALE", "zig_point", "zig_word_point", "zig_slow"]

#: Number of layers, the start of the tail and the area of one layer (Marsaglia and Tsang 2000,
#: the 256-layer constants; ``f`` not normalised).
ZIG_LAYERS = 256
ZIG_R = 3.6541528853610088
ZIG_V = 0.00492867323399
#: First channel of the slow path's blocks (attempt a, column c: ``ZIG_RETRY + 32 a + ch0 + c``).
ZIG_RETRY = 256
#: Attempts of the slow path before a draw keeps its last point (never reached in practice: of
#: the draws that take it, 45 % need a second attempt and then under 5 % a further one,
#: measured over 3.6 million draws).
ZIG_MAX_ATTEMPTS = 64
#: ``u = (w + 1/2) 2^-31 - 1``: a 32-bit word to a uniform in (-1, 1), exact in float64.
UNIFORM31_SCALE = 2.0**-31
#: ``u = (m + 1/2) 2^-23 - 1``: the 24 high bits m of a word to a uniform in (-1, 1).
UNIFORM23_SCALE = 2.0**-23


def _tables() -> tuple[np.ndarray, np.ndarray]:
    x = np.zeros(ZIG_LAYERS + 1)
    f = math.exp(-0.5 * ZIG_R * ZIG_R)
    x[0] = ZIG_V / f
    x[1] = ZIG_R
    for i in range(2, ZIG_LAYERS):
        x[i] = math.sqrt(-2.0 * math.log(ZIG_V / x[i - 1] + f))
        f = math.exp(-0.5 * x[i] * x[i])
    return x, x[1:] / x[:-1]


#: (257,) right edges of the layers, and (256,) the fast path's bounds ``X[i + 1] / X[i]``.
ZIG_X, ZIG_RATIO = _tables()


def zig_point(w_u, w_layer) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A ziggurat point from its two words: (u in (-1, 1), layer 0..255, x = u X[layer])."""
    u = (np.asarray(w_u, dtype=np.float64) + 0.5) * UNIFORM31_SCALE - 1.0
    layer = (np.asarray(w_layer, dtype=np.uint32) & np.uint32(0xFF)).astype(np.int64)
    return u, layer, u * ZIG_X[layer]


def zig_word_point(w) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A first point from one 32-bit word: its low 8 bits the layer, its high 24 bits m the
    uniform ``u = (m + 1/2) 2^-23 - 1`` in (-1, 1); ``x = u ZIG_X[layer]``."""
    w = np.asarray(w, dtype=np.uint32)
    u = ((w >> np.uint32(8)).astype(np.float64) + 0.5) * UNIFORM23_SCALE - 1.0
    layer = (w & np.uint32(0xFF)).astype(np.int64)
    return u, layer, u * ZIG_X[layer]


def zig_slow(x, u, layer, draw) -> np.ndarray:
    """Step 3 for the draws that left the fast path, vectorised over them (the module's rules).

    Parameters
    ----------
    x, u, layer : numpy.ndarray
        (P,) the first points of the P draws (:func:`zig_point`).
    draw : callable
        ``draw(a, k)`` -> (len(k), 4) uint32: the words of attempt a for the draws of index k.

    Returns
    -------
    numpy.ndarray
        (P,) float64: the draws.
    """
    x, u, layer = x.copy(), u.copy(), layer.copy()
    out = x.copy()
    tail = layer == 0
    todo = np.arange(x.size)
    for a in range(ZIG_MAX_ATTEMPTS):
        if todo.size == 0:
            break
        w = draw(a, todo)
        v1 = (w[:, 2].astype(np.float64) + 0.5) * 2.0**-32
        v2 = (w[:, 3].astype(np.float64) + 0.5) * 2.0**-32
        done = np.zeros(todo.size, dtype=bool)
        if a > 0:  # a new point for those not in the tail
            fresh = ~tail[todo]
            nu, nl, nx = zig_point(w[:, 0], w[:, 1])
            k = todo[fresh]
            u[k], layer[k], x[k] = nu[fresh], nl[fresh], nx[fresh]
            fast = fresh & (np.abs(nu) < ZIG_RATIO[nl])
            out[todo[fast]] = nx[fast]
            done |= fast
            tail[k] = layer[k] == 0
        t = tail[todo] & ~done
        xt = -np.log(v1) / ZIG_R
        ok_t = t & (-2.0 * np.log(v2) >= xt * xt)
        out[todo[ok_t]] = np.where(u[todo[ok_t]] < 0.0, -(ZIG_R + xt[ok_t]), ZIG_R + xt[ok_t])
        done |= ok_t
        lw, xw = layer[todo], x[todo]
        f0 = np.exp(-0.5 * (ZIG_X[lw] * ZIG_X[lw] - xw * xw))
        f1 = np.exp(-0.5 * (ZIG_X[lw + 1] * ZIG_X[lw + 1] - xw * xw))
        ok_w = ~tail[todo] & ~done & (f1 + v1 * (f0 - f1) < 1.0)
        out[todo[ok_w]] = xw[ok_w]
        done |= ok_w
        todo = todo[~done]
    if todo.size:  # never in practice: keep the last point
        out[todo] = x[todo]
    return out
