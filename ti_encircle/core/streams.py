"""Counter-based random streams for imperfect communication (issue 13): Philox-4x32-10 (NumPy).

A draw is a pure function of six whole numbers, so it has no state to carry, to split between
threads or to checkpoint: the same draw comes out whatever the launch mode (one fused launch or a
launch per step), the thread count, the order agents are visited in, or where a resumed run starts.

=========  ==========================  =======================================================
word       what                        range
=========  ==========================  =======================================================
key[0]     ``seed`` of the YAML section 0 .. 2^32 - 1
key[1]     ``member`` of the ensemble   0 .. 2^32 - 1 (members draw independent streams)
ctr[0]     ``step`` k (t = k dt)        0 .. 2^32 - 1
ctr[1]     ``receiver`` agent           0 .. 2^32 - 1 (0 the leader, 1..M the followers)
ctr[2]     ``sender`` agent             0 .. 2^32 - 1 (0 for the leader's link to a pinned one)
ctr[3]     ``channel``                  one of the ``CH_*`` constants below
=========  ==========================  =======================================================

A directed link is named by its (receiver, sender) pair, not by its place in a CSR array, so a
link keeps its stream when the graph is rebuilt (switching) or followers drop out.

The generator is Philox-4x32-10 (Salmon et al., "Parallel random numbers: as easy as 1, 2, 3",
SC 2011): ten rounds of a keyed bijection of 128-bit counters, the generator of Random123, cuRAND
and JAX; it passes BigCrush. :func:`philox4x32` is NumPy, vectorised over any broadcast shape of
its arguments; :func:`func_philox4x32` is the same rounds as a Taichi ``ti.func`` on u32/u64
arithmetic (32x32 -> 64 bit products), which Taichi 1.7 compiles on the CPU (and GPU) backends.

**Uniforms** come in two widths. The 52-bit pair (:func:`uniform_pair`, the Gilbert-Elliott,
dropout and sampled-exchange loss draws) takes 26 bits of each of two output words:
``u = (k + 1/2) 2^-52`` with ``k = (w0 >> 6) 2^26 + (w1 >> 6)`` in [0, 2^52). The 32-bit quad
(:func:`uniform_quad`, the explicit scheme's Bernoulli loss, four steps a block) takes one word
each: ``u = (w + 1/2) 2^-32``, four uniforms a block; the noise's ziggurat takes its uniforms in
(-1, 1) from the high 24 bits of a word. Both lie strictly inside
(0, 1), symmetric about 1/2, and every operation is exact in float64 (the scale is a power of
two), so **the NumPy and Taichi uniforms are equal bit for bit**.

**Gaussians** are exact standard normal draws by the ziggurat method from 32-bit words
(:mod:`ti_encircle.core.ziggurat`: 12 from three blocks, about 98.5 % of them by one table look-up,
one comparison and one multiplication, the rest by a slow path that takes more blocks). The fast
path agrees between NumPy and Taichi to the bit, the slow path (``exp``, ``log`` of each side's
maths library) to rounding.

The same rounds as Taichi ``ti.func`` helpers are in :mod:`ti_encircle.backends.taichi.streams`
(written separately: the reference backend shares no code with the Taichi side).
"""


from __future__ import annotations

import numpy as np

from .ziggurat import ZIG_RATIO, ZIG_RETRY, zig_slow, zig_word_point

__all__ = [
    "PHILOX_M0", "PHILOX_M1", "PHILOX_W0", "PHILOX_W1", "PHILOX_ROUNDS", "CH_NOISE",
    "N_NOISE_BLOCKS", "CH_BERNOULLI", "CH_LOSS", "CH_GE_TRANSITION", "CH_GE_INITIAL", "CH_DROPOUT", "WORD_MAX",
    "UNIFORM_SCALE", "UNIFORM32_SCALE", "CH_NOISE_SUM", "philox4x32", "uniform_pair",
    "uniform_quad", "normals12", "link_noise", "receiver_noise",
]

#: Philox-4x32 multipliers and Weyl key increments (Salmon et al. 2011, table 2).
PHILOX_M0, PHILOX_M1 = 0xD2511F53, 0xCD9E8D57
PHILOX_W0, PHILOX_W1 = 0x9E3779B9, 0xBB67AE85
PHILOX_ROUNDS = 10
#: Largest value of any key or counter word.
WORD_MAX = 2**32 - 1

# --- channels (ctr[3]): one block of 4 words = 2 52-bit uniforms, or 4 32-bit uniforms, per
# channel ------------------------------------------------------------------------------------------
#: Noise on the 12 broadcast columns of one link (see comm_links.BROADCAST_COLUMNS): channel
#: CH_NOISE + b gives the ziggurat words of columns 4 b .. 4 b + 3, b = 0..2 (:func:`normals12`;
#: the slow path's channels start at ``ziggurat.ZIG_RETRY``).
CH_NOISE = 0
N_NOISE_BLOCKS = 3
#: The summed noise of a receiver's links (no loss: :func:`receiver_noise`), with sender word 0:
#: channels CH_NOISE_SUM .. CH_NOISE_SUM + 2, as CH_NOISE's.
CH_NOISE_SUM = 12
#: Bernoulli packet loss of the explicit scheme: the block of step word k // 4 gives the 32-bit
#: uniforms of steps 4 (k // 4) .. 4 (k // 4) + 3, word k mod 4 that of step k.
CH_BERNOULLI = 4
#: Packet loss (the Gilbert-Elliott chain's, and the sampled scheme's messages): uniform 0
#: decides whether the packet of this step is lost.
CH_LOSS = 8
#: Gilbert-Elliott chain: uniform 0 decides the transition after this step.
CH_GE_TRANSITION = 9
#: Gilbert-Elliott chain: uniform 0 draws the link's initial state (at step 0).
CH_GE_INITIAL = 10
#: Random follower failure: uniform 0 of (step 0, receiver i, sender 0) gives follower i's time.
CH_DROPOUT = 11
# Taken by features elsewhere: 16 the disturbance (features/disturbance/spec.py), 24..26 the
# noise on each agent's own state (features/state_noise/spec.py); 256 and up the ziggurat's slow
# path (core/ziggurat.py).

_MASK32 = np.uint64(0xFFFFFFFF)
UNIFORM_SCALE = 2.0**-52
UNIFORM32_SCALE = 2.0**-32
#: 2 pi as float64 (a Taichi literal would take the default float type, f32 unless set).
TWO_PI = 2.0 * np.pi


def _words(x, name: str) -> np.ndarray:
    a = np.asarray(x)
    if a.dtype.kind not in "iu":
        raise TypeError(f"{name}: expected whole numbers, got dtype {a.dtype}")
    if a.size and (a.min() < 0 or a.max() > WORD_MAX):
        raise ValueError(f"{name}: every value must be in 0 .. 2^32 - 1, got "
                         f"{a.min()} .. {a.max()}")
    return a.astype(np.uint64)


def philox4x32(c0, c1, c2, c3, k0, k1) -> np.ndarray:
    """Philox-4x32-10 of counter (c0, c1, c2, c3) under key (k0, k1), NumPy.

    Parameters
    ----------
    c0, c1, c2, c3, k0, k1 : int or array_like of int
        Words in 0 .. 2^32 - 1, broadcast together to a common shape S.

    Returns
    -------
    numpy.ndarray
        (*S, 4) uint32: the four output words.
    """
    c = np.broadcast_arrays(*(_words(v, n) for v, n in
                              ((c0, "c0"), (c1, "c1"), (c2, "c2"), (c3, "c3"), (k0, "k0"),
                               (k1, "k1"))))
    x0, x1, x2, x3, key0, key1 = (np.array(v, dtype=np.uint64) for v in c)
    m0, m1 = np.uint64(PHILOX_M0), np.uint64(PHILOX_M1)
    w0, w1 = np.uint64(PHILOX_W0), np.uint64(PHILOX_W1)
    s32 = np.uint64(32)
    with np.errstate(over="ignore"):
        for r in range(PHILOX_ROUNDS):
            if r:
                key0 = (key0 + w0) & _MASK32
                key1 = (key1 + w1) & _MASK32
            p0 = x0 * m0  # < 2^64: exact in uint64
            p1 = x2 * m1
            hi0, lo0 = p0 >> s32, p0 & _MASK32
            hi1, lo1 = p1 >> s32, p1 & _MASK32
            x0, x1, x2, x3 = hi1 ^ x1 ^ key0, lo1, hi0 ^ x3 ^ key1, lo0
    return np.stack([x0, x1, x2, x3], axis=-1).astype(np.uint32)


def uniform_pair(seed, member, step, receiver, sender, channel) -> np.ndarray:
    """Two uniforms in (0, 1) per counter, NumPy (bit-identical to :func:`func_uniform_pair`).

    Parameters
    ----------
    seed, member, step, receiver, sender, channel : int or array_like of int
        The six words of the module table, broadcast to a common shape S.

    Returns
    -------
    numpy.ndarray
        (*S, 2) float64, each value ``(k + 1/2) 2^-52`` with k a 52-bit integer.
    """
    w = philox4x32(step, receiver, sender, channel, seed, member).astype(np.uint64)
    s6, s26 = np.uint64(6), np.uint64(26)
    ka = ((w[..., 0] >> s6) << s26) | (w[..., 1] >> s6)
    kb = ((w[..., 2] >> s6) << s26) | (w[..., 3] >> s6)
    return (np.stack([ka, kb], axis=-1).astype(np.float64) + 0.5) * UNIFORM_SCALE


def uniform_quad(seed, member, step, receiver, sender, channel) -> np.ndarray:
    """Four 32-bit uniforms in (0, 1) per counter, NumPy (bit-identical to
    :func:`func_uniform_quad`): ``(w + 1/2) 2^-32`` of each output word w.

    Returns
    -------
    numpy.ndarray
        (*S, 4) float64.
    """
    w = philox4x32(step, receiver, sender, channel, seed, member)
    return (w.astype(np.float64) + 0.5) * UNIFORM32_SCALE


def normals12(seed, member, step, receiver, sender, channel0) -> np.ndarray:
    """12 standard normal draws per counter by the ziggurat (:mod:`.ziggurat`), NumPy.

    Parameters
    ----------
    seed, member, step, receiver, sender : int or array_like of int
        Broadcast to a common shape S.
    channel0 : int
        The first of the three channels ``channel0 .. channel0 + 2`` (the slow path's blocks:
        channels ``ZIG_RETRY + 32 a + channel0 + c``).

    Returns
    -------
    numpy.ndarray
        (*S, 12) float64; equal to :func:`func_normals12` to the bit on the fast path (about
        98.5 % of the draws) and to rounding on the slow path.
    """
    words = np.broadcast_arrays(*(np.asarray(v, dtype=np.int64) for v in
                                  (seed, member, step, receiver, sender)))
    sd, mb, st, rc, sn = words
    w = np.concatenate([philox4x32(st, rc, sn, channel0 + b, sd, mb)
                        for b in range(N_NOISE_BLOCKS)], axis=-1)  # (*S, 12)
    u, layer, x = zig_word_point(w)
    slow = ~(np.abs(u) < ZIG_RATIO[layer])
    if slow.any():
        sd, mb, st, rc, sn = (np.broadcast_to(v[..., None], x.shape)[slow] for v in words)
        col = np.broadcast_to(np.arange(12), x.shape)[slow]

        def draw(a, k):
            return philox4x32(st[k], rc[k], sn[k], ZIG_RETRY + 32 * a + channel0 + col[k],
                              sd[k], mb[k])

        x[slow] = zig_slow(x[slow], u[slow], layer[slow], draw)
    return x


def _noise12(seed, member, step, receiver, sender, channel0, std) -> np.ndarray:
    std = np.asarray(std, dtype=np.float64).reshape(3)
    g = normals12(seed, member, step, receiver, sender, channel0)
    return g * np.tile(np.repeat(std, 2), 2)


def link_noise(seed, member, step, receiver, sender, std) -> np.ndarray:
    """Additive noise on the 12 broadcast columns of one directed link at one step, NumPy.

    Parameters
    ----------
    seed, member, step, receiver, sender : int or array_like of int
        Broadcast to a common shape S.
    std : array_like
        (3,) standard deviations of the p, v and a levels (m, m/s, m/s^2); the same for both
        observers' columns.

    Returns
    -------
    numpy.ndarray
        (*S, 12) float64: column c has std ``std[(c % 6) // 2]`` (layout of
        ``comm_links.BROADCAST_COLUMNS``); channel ``CH_NOISE + c // 4``, Gaussian ``c % 4``.
    """
    return _noise12(seed, member, step, receiver, sender, CH_NOISE, std)


def receiver_noise(seed, member, step, receiver, std) -> np.ndarray:
    """The noise summed over the links into one receiver at one step, per unit weight, NumPy.

    Without loss a receiver uses its links' noise only through ``sum_j a_ij n_ij`` (the
    neighbour sums of (9), (16)); the n_ij are independent, so that sum is one Gaussian per
    column of variance ``std_c^2 sum_j a_ij^2``: the caller multiplies this draw by
    ``sqrt(sum_j a_ij^2)`` over the receiver's live links (docs/communication.md, "Random
    streams").

    Returns
    -------
    numpy.ndarray
        (*S, 12) float64, as :func:`link_noise` with sender word 0 and channels
        ``CH_NOISE_SUM + c // 4``.
    """
    return _noise12(seed, member, step, receiver, 0, CH_NOISE_SUM, std)
