"""The counter-based streams of imperfect communication: Philox-4x32-10, NumPy and Taichi.

Statistical checks use fixed seeds (deterministic) and bounds at 99.9 % two-sided confidence
(z = 3.29) unless a test says otherwise.
"""


import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import types

from ti_encircle.core import streams as _np_streams
from ti_encircle.backends.taichi import streams as _ti_streams

#: The NumPy and the Taichi streams under one name (the tests compare the two).
cs = types.SimpleNamespace(**{**vars(_np_streams), **vars(_ti_streams)})

ROOT = Path(__file__).resolve().parent.parent
Z = 3.29  # 99.9 % two-sided


def _counters(n: int, seed: int = 1) -> np.ndarray:
    """(6, n) int64 words, random plus the edge values 0 and 2^32 - 1 in every word."""
    c = np.random.default_rng(seed).integers(0, 2**32, size=(6, n), dtype=np.int64)
    c[:, 0] = 0
    c[:, 1] = cs.WORD_MAX
    return c


def test_philox_known_answers():
    # the known-answer vectors of Random123 (kat_vectors, philox4x32_10)
    m = cs.WORD_MAX
    assert cs.philox4x32(0, 0, 0, 0, 0, 0).tolist() == [0x6627E8D5, 0xE169C58D, 0xBC57AC4C,
                                                         0x9B00DBD8]
    assert cs.philox4x32(m, m, m, m, m, m).tolist() == [0x408F276D, 0x41C83B0E, 0xA20BC7C6,
                                                        0x6D5451FD]
    assert cs.philox4x32(0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344, 0xA4093822,
                         0x299F31D0).tolist() == [0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1]


def test_words_out_of_range_are_refused():
    with pytest.raises(ValueError, match="0 .. 2"):
        cs.uniform_pair(-1, 0, 0, 0, 0, 0)
    with pytest.raises(ValueError, match="0 .. 2"):
        cs.uniform_pair(0, 0, 2**32, 0, 0, 0)
    with pytest.raises(TypeError, match="whole numbers"):
        cs.uniform_pair(0.5, 0, 0, 0, 0, 0)


def test_uniforms_lie_strictly_inside_the_unit_interval():
    u = cs.uniform_pair(*_counters(100_000))
    assert u.min() > 0 and u.max() < 1
    k = u / 2.0**-52 - 0.5  # (k + 1/2) 2^-52 with k a 52-bit integer
    assert np.array_equal(k, np.round(k)) and k.max() < 2**52
    u = cs.uniform_quad(*_counters(100_000))
    assert u.min() > 0 and u.max() < 1
    w = u / 2.0**-32 - 0.5  # (w + 1/2) 2^-32 with w an output word
    assert np.array_equal(w, cs.philox4x32(*_counters(100_000)[[2, 3, 4, 5, 0, 1]]))


def test_ziggurat_layers_have_equal_areas_and_close_at_the_top():
    """The tables of core.ziggurat: every layer (the rectangle of width X[i] between the heights
    f(X[i]) and f(X[i+1]), and the base's rectangle plus the tail) has the area V, the top layer
    ends at f = 1, and the normal's mass on (0, inf) is the 256 layers' less what lies outside
    the curve (the test integrates f exactly with erf)."""
    from math import erf, exp, pi, sqrt

    from ti_encircle.core.ziggurat import ZIG_LAYERS, ZIG_R, ZIG_RATIO, ZIG_V, ZIG_X

    f = np.exp(-0.5 * ZIG_X**2)
    areas = ZIG_X[1:-1] * (f[2:] - f[1:-1])  # layers 1 .. 254 (rectangle under the curve's box)
    assert np.allclose(areas, ZIG_V, rtol=1e-9, atol=0)
    tail = sqrt(pi / 2) * (1 - erf(ZIG_R / sqrt(2)))
    assert abs(ZIG_R * exp(-0.5 * ZIG_R**2) + tail - ZIG_V) < 1e-12  # the base: box plus tail
    assert abs(ZIG_V / ZIG_X[ZIG_LAYERS - 1] + f[ZIG_LAYERS - 1] - 1) < 1e-9  # the top
    assert np.all(np.diff(ZIG_X) < 0) and ZIG_X[-1] == 0 and np.all(ZIG_RATIO < 1)


# ----------------------------------------------------------------------------- Taichi = NumPy
def _taichi_draws(c: np.ndarray, chunks: int = 1) -> np.ndarray:
    """(n, 30): uniforms (2 of 52 bits, 4 of 32), link noise (12), summed noise (12) from the
    ti.funcs, in ``chunks`` launches over consecutive slices."""
    from ti_encircle.backends.taichi.engine import ensure_taichi

    ensure_taichi("cpu")
    kernel = _kernel()
    out = np.zeros((c.shape[1], 30))
    for part in np.array_split(np.arange(c.shape[1]), chunks):
        cc = np.ascontiguousarray(c[:, part].T)
        o = np.zeros((len(part), 30))
        kernel(cc, o, 0.1, 0.02, 0.003)
        out[part] = o
    return out


_KERNEL = []


def _kernel():
    if _KERNEL:
        return _KERNEL[0]
    import taichi as ti

    @ti.kernel
    def draws(c: ti.types.ndarray(dtype=ti.i64, ndim=2), out: ti.types.ndarray(dtype=ti.f64, ndim=2),
              sp: ti.f64, sv: ti.f64, sa: ti.f64):
        for i in range(c.shape[0]):
            u = cs.func_uniform_pair(c[i, 0], c[i, 1], c[i, 2], c[i, 3], c[i, 4], c[i, 5])
            v = cs.func_uniform_quad(c[i, 0], c[i, 1], c[i, 2], c[i, 3], c[i, 4], c[i, 5])
            n = cs.func_link_noise(c[i, 0], c[i, 1], c[i, 2], c[i, 3], c[i, 4], sp, sv, sa)
            r = cs.func_receiver_noise(c[i, 0], c[i, 1], c[i, 2], c[i, 3], sp, sv, sa)
            out[i, 0] = u[0]
            out[i, 1] = u[1]
            for j in ti.static(range(4)):
                out[i, 2 + j] = v[j]
            for j in ti.static(range(12)):
                out[i, 6 + j] = n[j]
                out[i, 18 + j] = r[j]

    _KERNEL.append(draws)
    return draws


def _numpy_draws(c: np.ndarray) -> np.ndarray:
    std = [0.1, 0.02, 0.003]
    return np.concatenate([cs.uniform_pair(*c), cs.uniform_quad(*c),
                           cs.link_noise(*c[:5], std), cs.receiver_noise(*c[:4], std)], axis=1)


def test_taichi_and_numpy_draw_the_same_numbers():
    c = _counters(200_000)
    ti_out, np_out = _taichi_draws(c), _numpy_draws(c)
    # uniforms: bit for bit (every operation exact in float64)
    assert np.array_equal(ti_out[:, :6], np_out[:, :6])
    # Gaussians (the ziggurat): to the bit on its fast path, to rounding of exp/log elsewhere
    g_err = np.abs(ti_out[:, 6:] - np_out[:, 6:])
    scale = np.maximum(np.abs(np_out[:, 6:]), np.array([0.1, 0.1, 0.02, 0.02, 0.003, 0.003] * 4))
    assert np.all(g_err <= 16 * np.finfo(float).eps * scale)
    from ti_encircle.core.ziggurat import ZIG_RATIO, zig_word_point

    w = np.concatenate([cs.philox4x32(c[2], c[3], c[4], b, c[0], c[1]) for b in range(3)], 1)
    u, layer, _ = zig_word_point(w)
    fast = np.abs(u) < ZIG_RATIO[layer]  # the link noise's fast-path draws
    assert 0.98 < fast.mean() < 0.99
    assert np.array_equal(ti_out[:, 6:18][fast], np_out[:, 6:18][fast])


def test_draws_do_not_depend_on_how_they_are_launched():
    c = _counters(20_000, seed=5)
    one = _taichi_draws(c, chunks=1)
    many = _taichi_draws(c, chunks=7)
    rev = _taichi_draws(c[:, ::-1].copy(), chunks=3)[::-1]
    assert np.array_equal(one, many) and np.array_equal(one, rev)


_CHILD = r"""
import json, sys
import numpy as np
sys.path.insert(0, {tests!r})
from ti_encircle.backends.taichi.engine import ensure_taichi
ensure_taichi("cpu", threads=1)
import test_comm_streams as t
c = t._counters(20_000, seed=9)
print(json.dumps(t._taichi_draws(c).tolist()))
"""


def test_draws_do_not_depend_on_the_thread_count():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, "-c", _CHILD.format(tests=str(ROOT / "tests"))], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    one_thread = np.array(json.loads(res.stdout.strip().splitlines()[-1]))
    assert np.array_equal(one_thread, _taichi_draws(_counters(20_000, seed=9)))


# ----------------------------------------------------------------------------- statistics
N = 1 << 18


def _stream(seed=7, member=0, receiver=3, sender=4, channel=cs.CH_LOSS):
    return cs.uniform_pair(seed, member, np.arange(N), receiver, sender, channel)


def test_uniforms_are_uniform():
    u = _stream().ravel()
    n = u.size
    assert abs(u.mean() - 0.5) < Z * np.sqrt(1 / 12 / n)
    assert abs(u.var() - 1 / 12) < Z * np.sqrt(1 / 180 / n)  # Var of (u - 1/2)^2 = 1/180
    assert stats.kstest(u, "uniform").pvalue > 0.001
    counts = np.bincount((u * 64).astype(int), minlength=64)
    assert stats.chisquare(counts).pvalue > 0.001


def test_gaussians_are_standard_normal():
    g12 = cs.normals12(11, 2, np.arange(N // 4), 5, 0, cs.CH_NOISE)
    g = g12.ravel()
    n = g.size
    assert abs(g.mean()) < Z / np.sqrt(n)
    assert abs(g.var() - 1) < Z * np.sqrt(2 / n)
    assert abs(stats.skew(g)) < Z * np.sqrt(6 / n)
    assert abs(stats.kurtosis(g)) < Z * np.sqrt(24 / n)
    assert stats.kstest(g, "norm").pvalue > 0.001
    # the tails: P(|g| > 3) and P(|g| > R) (the ziggurat's own tail) within their binomial
    # bounds, and the shape beyond R and in the wedges (2 < |g| < R, the slow path's) by KS
    from ti_encircle.core.ziggurat import ZIG_R

    for edge in (3.0, ZIG_R):
        p = 2 * stats.norm.sf(edge)
        assert abs(np.mean(np.abs(g) > edge) - p) < Z * np.sqrt(p * (1 - p) / n)
    far = np.abs(g[np.abs(g) > ZIG_R])
    cdf_far = lambda x: (stats.norm.cdf(x) - stats.norm.cdf(ZIG_R)) / stats.norm.sf(ZIG_R)
    assert stats.kstest(far, cdf_far).pvalue > 0.001
    mid = np.abs(g[(np.abs(g) > 2.0) & (np.abs(g) < ZIG_R)])
    cdf_mid = lambda x: ((stats.norm.cdf(x) - stats.norm.cdf(2.0))
                         / (stats.norm.cdf(ZIG_R) - stats.norm.cdf(2.0)))
    assert stats.kstest(mid, cdf_mid).pvalue > 0.001
    # the 12 Gaussians of one counter are uncorrelated
    c = np.corrcoef(g12.T)
    assert np.max(np.abs(c - np.eye(12))) < Z / np.sqrt(g12.shape[0]) * 1.5  # 66 pairs


@pytest.mark.parametrize("word", ["step", "receiver", "sender", "channel", "member", "seed"])
def test_neighbouring_counters_are_uncorrelated(word):
    base = dict(seed=7, member=1, step=np.arange(N), receiver=3, sender=4, channel=cs.CH_LOSS)
    nxt = dict(base)
    if word == "step":
        nxt["step"] = base["step"] + 1
    else:
        nxt[word] = base[word] + 1
    a = cs.uniform_pair(**base)[:, 0]
    b = cs.uniform_pair(**nxt)[:, 0]
    assert abs(np.corrcoef(a, b)[0, 1]) < Z / np.sqrt(N)
    assert np.mean(a == b) == 0.0
    # nor do they move together in rank or in their low bits
    assert abs(stats.spearmanr(a, b).statistic) < Z / np.sqrt(N)
    assert stats.chisquare(np.bincount(((a * 8).astype(int) * 8 + (b * 8).astype(int)),
                                       minlength=64)).pvalue > 0.001


def test_streams_are_reproducible():
    a = cs.link_noise(42, 3, np.arange(1000), 7, 2, [0.1, 0.2, 0.3])
    b = cs.link_noise(42, 3, np.arange(1000), 7, 2, [0.1, 0.2, 0.3])
    assert np.array_equal(a, b)
    # one value drawn alone equals the same value drawn in a batch (no state)
    assert np.array_equal(cs.link_noise(42, 3, 500, 7, 2, [0.1, 0.2, 0.3]), a[500])


def test_seeds_members_and_links_draw_different_streams():
    M = N // 4
    ref = cs.normals12(1, 0, np.arange(M), 3, 4, cs.CH_NOISE).ravel()
    for other in (cs.normals12(2, 0, np.arange(M), 3, 4, cs.CH_NOISE),  # seed
                  cs.normals12(1, 1, np.arange(M), 3, 4, cs.CH_NOISE),  # member
                  cs.normals12(1, 0, np.arange(M), 4, 3, cs.CH_NOISE),  # the reverse link
                  cs.normals12(1, 0, np.arange(M), 3, 0, cs.CH_NOISE_SUM)):  # summed noise
        o = other.ravel()
        assert np.mean(o == ref) == 0.0
        assert abs(np.corrcoef(o, ref)[0, 1]) < Z / np.sqrt(ref.size)


def test_link_noise_has_the_standard_deviation_of_its_level():
    std = np.array([0.5, 0.05, 0.005])
    g = cs.link_noise(3, 0, np.arange(N // 4), 9, 1, std)
    want = np.tile(np.repeat(std, 2), 2)
    n = g.shape[0]
    assert np.all(np.abs(g.std(axis=0) / want - 1) < Z * np.sqrt(1 / (2 * n)))
    c = np.corrcoef(g.T)
    assert np.max(np.abs(c - np.eye(12))) < Z / np.sqrt(n) * 1.5  # 66 pairs: a looser bound
    assert np.all(cs.link_noise(3, 0, 0, 9, 1, [0, 0, 0]) == 0.0)
    # the summed noise per unit weight: the same law, its own stream
    r = cs.receiver_noise(3, 0, np.arange(N // 4), 9, std)
    assert np.all(np.abs(r.std(axis=0) / want - 1) < Z * np.sqrt(1 / (2 * n)))
    assert np.max(np.abs(np.corrcoef(r.T) - np.eye(12))) < Z / np.sqrt(n) * 1.5


def test_taichi_philox_reproduces_the_known_answers():
    import taichi as ti

    from ti_encircle.backends.taichi.engine import ensure_taichi

    ensure_taichi("cpu")

    @ti.kernel
    def words(c: ti.types.ndarray(dtype=ti.i64, ndim=2), out: ti.types.ndarray(dtype=ti.i64, ndim=2)):
        for i in range(c.shape[0]):
            w = cs.func_philox4x32(c[i, 0], c[i, 1], c[i, 2], c[i, 3], c[i, 4], c[i, 5])
            for j in ti.static(range(4)):
                out[i, j] = ti.cast(w[j], ti.i64)

    m = cs.WORD_MAX
    c = np.array([[0] * 6, [m] * 6, [0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344, 0xA4093822,
                                     0x299F31D0]], dtype=np.int64)
    out = np.zeros((3, 4), np.int64)
    words(c, out)
    assert out.tolist() == [[0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8],
                            [0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD],
                            [0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1]]
    rand = _counters(5000, seed=3)
    out = np.zeros((5000, 4), np.int64)
    words(np.ascontiguousarray(rand.T), out)
    assert np.array_equal(out, cs.philox4x32(*rand).astype(np.int64))
