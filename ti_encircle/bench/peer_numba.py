"""An independent Numba implementation of the explicit step: the bench's peer (``--peer numba``).

It exists to keep the Taichi engine honest: ``ti-encircle bench --peer numba`` times it side by
side with the engine on the same :class:`~ti_encircle.problem.build.Problem`. It shares the
``Problem`` arrays (the inputs) and the column layout of :mod:`ti_encircle.problem.build` with the
engine, and no step code: it is written here from the paper's equations and docs/model.md's
"The discrete schemes", as a careful hand-written Numba step:

* one pass over the agents per (sub-)step; a follower's pass reads its state row into locals,
  runs one loop over its CSR row that accumulates all twelve neighbour sums z of (9) and (16)
  at once, and writes its whole new row at the end (every load before every store, so the
  compiler need not assume that ``dst`` aliases ``src``);
* one swarm: the whole time loop in one ``@njit`` function; each (sub-)step a ``prange`` over
  blocks of followers (:data:`CHUNKS_PER_THREAD` a thread) with max-reductions of the
  diagnostics, so both cores work on every step. Swarms below :data:`PARALLEL_MIN_AGENTS`
  agents run the same pass serially (a parallel region per step costs more than it saves);
* an ensemble: ``prange`` over members, each member's time loop serial.

``fastmath`` is off (every operation in the engine's order: the two agree bit for bit,
``tests/test_peer_precision.py``). The loop over a block of followers (:func:`_followers`, the
one copy of the step's code, which every path calls) is compiled with ``parallel=True`` although
it has no ``prange``: it starts no thread, but Numba's parallel pipeline compiles it into
faster code (measured on this project's 2-core machine, 1 thread: about 0.55-0.75x the time per
agent-step of the same loop compiled without it, the results bit-identical).

The same per-step diagnostics as the engine: the last steps at which the squared target- and
leader-observer errors exceed the tolerance (settling), the peak |u| of (21), the sub-step rule
``n_k = max(1, ceil(dt rho rowsum / limit))`` with its redo of a step whose guess was wrong, and
the finiteness of every value written. No time series is recorded (the bench times the step).

Numba is an optional extra (``pip install 'ti_encircle[numba]'``); importing this module without
it raises :class:`~ti_encircle.errors.ConfigError` saying so.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..errors import ConfigError, SimulationError
from ..problem.build import INTEGRAL, K1, K2, K3, SIGMA, COS, SIN, Problem

try:
    import numba
    from numba import njit, prange
    from numba.core.errors import NumbaPerformanceWarning
except ImportError:  # pragma: no cover - exercised only where the extra is missing
    raise ConfigError(["--peer numba: Numba is not installed; install the optional extra with "
                       "pip install 'ti_encircle[numba]' (or pip install numba)"]) from None

#: Swarms of at least this many agents run each step's pass in parallel over followers.
PARALLEL_MIN_AGENTS = 256
#: Blocks of followers per thread in the parallel pass (one set of maxima per block).
CHUNKS_PER_THREAD = 4
#: A written value beyond this magnitude counts as overflowed (as in the engine).
OVERFLOW = 1.0e300
# indices of the peer's result vector
R_LAST_T, R_LAST_L, R_PEAK_U, R_SUB_TOTAL, R_SUB_MAX, R_FAIL, R_FAIL_STEP, R_PARITY = range(8)
N_RESULT = 8
# fast-math off; compiled code cached on disk (a later process loads it in about a second)
_OPT = {"error_model": "numpy", "fastmath": False, "cache": True}


@njit(**_OPT)
def _sgn(x):
    """sign(x), sign(0) = 0, without a branch (the sign of a chattering z is unpredictable)."""
    return (1.0 if x > 0.0 else 0.0) - (1.0 if x < 0.0 else 0.0)


@njit(**_OPT)
def _observer(o, drift, z, g_sig, g_sgn, h):
    """One observer column of (9) or (16) over h: ``o + h (drift - g_sig sig^2(z) - g_sgn
    sign(z))`` with ``sig^2(z) = z |z|``."""
    return o + h * (drift - g_sig * z * abs(z) - g_sgn * _sgn(z))


@njit(**_OPT)
def _norm2(dx, dy):
    """dx^2 + dy^2 (a squared observer error of one level)."""
    return dx * dx + dy * dy


@njit(**_OPT)
def _coordinate(p, v, a, integral, ep, ev, ea, k1, k2, k3, sigma, r, h):
    """One coordinate of an agent: sliding surface (20), control (21), explicit Euler of (1),
    (3), (4) and of the surface's integral. Returns (p', v', a', integral', |u|)."""
    w = k3 * ea + k2 * ev + k1 * ep
    u = ea - w / r - sigma / r * _sgn(ea + integral)
    return p + h * v, v + h * a, a + h * (-r * a + r * u), integral + h * w, abs(u)


# inlined into the loop over a block (Numba does not inline it on its own, and a call per agent
# ran at about twice the time); the small helpers above are left to LLVM, which inlines them
@njit(inline="always", **_OPT)
def _follower(src, dst, tsrc, ld, params, indptr, indices, a0, r, ra, h, i, first):
    """One explicit Euler (sub-)step of follower i (1..M) from ``src`` to ``dst``; ``ld`` is the
    leader's row of ``src``, ``ra`` = r_sign r (the drift of (16)'s acceleration level).
    Returns (rho_i, et2_i, el2_i, |u_i|_inf, bad_i)."""
    q = i - 1
    s = src[i]
    px, py, vx, vy, ax, ay = s[0], s[1], s[2], s[3], s[4], s[5]
    # (9) phi_p, phi_v, phi_a and (16) p^, v^, a^, each (x, y): columns 6..17
    o0, o1, o2, o3, o4, o5 = s[6], s[7], s[8], s[9], s[10], s[11]
    o6, o7, o8, o9, o10, o11 = s[12], s[13], s[14], s[15], s[16], s[17]
    ix, iy = s[18], s[19]
    # z = sum_j a_ij (o_i - o_j) + a_i0 (o_i - ref): one pass over the CSR row for all twelve
    z0 = z1 = z2 = z3 = z4 = z5 = z6 = z7 = z8 = z9 = z10 = z11 = 0.0
    for e in range(indptr[q], indptr[q + 1]):
        nb = src[indices[e] + 1]
        z0 += o0 - nb[6]
        z1 += o1 - nb[7]
        z2 += o2 - nb[8]
        z3 += o3 - nb[9]
        z4 += o4 - nb[10]
        z5 += o5 - nb[11]
        z6 += o6 - nb[12]
        z7 += o7 - nb[13]
        z8 += o8 - nb[14]
        z9 += o9 - nb[15]
        z10 += o10 - nb[16]
        z11 += o11 - nb[17]
    pin = a0[q]  # the references (10): the target's state for (9), the leader's for (16)
    z0 += pin * (o0 - tsrc[0])
    z1 += pin * (o1 - tsrc[1])
    z2 += pin * (o2 - tsrc[2])
    z3 += pin * (o3 - tsrc[3])
    z4 += pin * (o4 - tsrc[4])
    z5 += pin * (o5 - tsrc[5])
    z6 += pin * (o6 - ld[0])
    z7 += pin * (o7 - ld[1])
    z8 += pin * (o8 - ld[2])
    z9 += pin * (o9 - ld[3])
    z10 += pin * (o10 - ld[4])
    z11 += pin * (o11 - ld[5])
    g = params[i]
    al0, al1, al2, be0, be1, be2 = g[0], g[1], g[2], g[3], g[4], g[5]
    ga0, ga1, ga2, ka0, ka1, ka2 = g[6], g[7], g[8], g[9], g[10], g[11]
    # stiffness of the sub-step rule: max of 2 g |z| over both observers, levels, coordinates
    rho = max(2.0 * al0 * abs(z0), 2.0 * al0 * abs(z1), 2.0 * al1 * abs(z2),
              2.0 * al1 * abs(z3), 2.0 * al2 * abs(z4), 2.0 * al2 * abs(z5),
              2.0 * ga0 * abs(z6), 2.0 * ga0 * abs(z7), 2.0 * ga1 * abs(z8),
              2.0 * ga1 * abs(z9), 2.0 * ga2 * abs(z10), 2.0 * ga2 * abs(z11))
    et2 = 0.0
    el2 = 0.0
    if first:  # squared observer errors, max over the levels p, v, a
        et2 = max(_norm2(o0 - tsrc[0], o1 - tsrc[1]), _norm2(o2 - tsrc[2], o3 - tsrc[3]),
                  _norm2(o4 - tsrc[4], o5 - tsrc[5]))
        el2 = max(_norm2(o6 - ld[0], o7 - ld[1]), _norm2(o8 - ld[2], o9 - ld[3]),
                  _norm2(o10 - ld[4], o11 - ld[5]))
    # (9): drifts phi_v, phi_a, -r phi_a; (16): v^, a^, r_sign r a^
    n0 = _observer(o0, o2, z0, al0, be0, h)
    n1 = _observer(o1, o3, z1, al0, be0, h)
    n2 = _observer(o2, o4, z2, al1, be1, h)
    n3 = _observer(o3, o5, z3, al1, be1, h)
    n4 = _observer(o4, -r * o4, z4, al2, be2, h)
    n5 = _observer(o5, -r * o5, z5, al2, be2, h)
    n6 = _observer(o6, o8, z6, ga0, ka0, h)
    n7 = _observer(o7, o9, z7, ga0, ka0, h)
    n8 = _observer(o8, o10, z8, ga1, ka1, h)
    n9 = _observer(o9, o11, z9, ga1, ka1, h)
    n10 = _observer(o10, ra * o10, z10, ga2, ka2, h)
    n11 = _observer(o11, ra * o11, z11, ga2, ka2, h)
    # (19): the slot is the leader's offset from the target, both from the follower's own
    # observers, rotated by 2 pi i / N: e_l = x_l - phi_l - R_i (hat_l - phi_l)
    co = g[COS]
    si = g[SIN]
    dx = o6 - o0
    dy = o7 - o1
    epx = px - o0 - (co * dx - si * dy)
    epy = py - o1 - (si * dx + co * dy)
    dx = o8 - o2
    dy = o9 - o3
    evx = vx - o2 - (co * dx - si * dy)
    evy = vy - o3 - (si * dx + co * dy)
    dx = o10 - o4
    dy = o11 - o5
    eax = ax - o4 - (co * dx - si * dy)
    eay = ay - o5 - (si * dx + co * dy)
    k1, k2, k3, sigma = g[K1], g[K2], g[K3], g[SIGMA]
    npx, nvx, nax, nix, ux = _coordinate(px, vx, ax, ix, epx, evx, eax, k1, k2, k3, sigma, r, h)
    npy, nvy, nay, niy, uy = _coordinate(py, vy, ay, iy, epy, evy, eay, k1, k2, k3, sigma, r, h)
    d = dst[i]
    d[0], d[1], d[2], d[3], d[4], d[5] = npx, npy, nvx, nvy, nax, nay
    d[6], d[7], d[8], d[9], d[10], d[11] = n0, n1, n2, n3, n4, n5
    d[12], d[13], d[14], d[15], d[16], d[17] = n6, n7, n8, n9, n10, n11
    d[18], d[19] = nix, niy
    total = (n0 + n1 + n2 + n3 + n4 + n5 + n6 + n7 + n8 + n9 + n10 + n11
             + npx + nvx + nax + nix + npy + nvy + nay + niy)
    return rho, et2, el2, max(ux, uy), (0.0 if abs(total) <= OVERFLOW else 1.0)


@njit(**_OPT)
def _leader(src, dst, tsrc, tdst, params, loff, r, h):
    """The leader's step (errors (18): its offset from the target less its slot l (cos, sin)
    theta0) and the target's (2), which has no input. Returns (|u_0|_inf, bad)."""
    total = 0.0
    umax = 0.0
    g = params[0]
    for c in range(2):
        tdst[c] = tsrc[c] + h * tsrc[2 + c]
        tdst[2 + c] = tsrc[2 + c] + h * tsrc[4 + c]
        tdst[4 + c] = tsrc[4 + c] - h * r * tsrc[4 + c]
        total += tdst[c] + tdst[2 + c] + tdst[4 + c]
    for c in range(2):
        ep = src[0, c] - tsrc[c] - loff[c]
        ev = src[0, 2 + c] - tsrc[2 + c]
        ea = src[0, 4 + c] - tsrc[4 + c]
        n_p, n_v, n_a, n_i, u = _coordinate(src[0, c], src[0, 2 + c], src[0, 4 + c],
                                            src[0, INTEGRAL + c], ep, ev, ea, g[K1], g[K2],
                                            g[K3], g[SIGMA], r, h)
        dst[0, c] = n_p
        dst[0, 2 + c] = n_v
        dst[0, 4 + c] = n_a
        dst[0, INTEGRAL + c] = n_i
        total += n_p + n_v + n_a + n_i
        umax = max(umax, u)
    return umax, (0.0 if abs(total) <= OVERFLOW else 1.0)


# parallel=True without a prange: it starts no thread, but Numba's parallel pipeline compiles the
# loop faster (module docstring); each pass below calls it, so it is compiled once
@njit(parallel=True, **_OPT)
def _followers(src, dst, tsrc, params, indptr, indices, a0, r, ra, h, first, lo, hi):
    """Followers ``lo <= i < hi`` in turn, src -> dst; returns (rho, et2, el2, umax, bad), their
    maxima."""
    ld = src[0]
    rho = 0.0
    et2 = 0.0
    el2 = 0.0
    umax = 0.0
    bad = 0.0
    for i in range(lo, hi):
        a, b, c, d, e = _follower(src, dst, tsrc, ld, params, indptr, indices, a0, r, ra, h, i,
                                  first)
        rho = max(rho, a)
        et2 = max(et2, b)
        el2 = max(el2, c)
        umax = max(umax, d)
        bad = max(bad, e)
    return rho, et2, el2, umax, bad


@njit(parallel=True, **_OPT)
def _pass_parallel(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r, ra, h, first,
                   n_blocks):
    """One (sub-)step of every agent, src -> dst, ``prange`` over ``n_blocks`` blocks of
    followers; returns (rho, et2, el2, umax, bad), the maxima over the agents (Numba's parallel
    max-reductions)."""
    umax, bad = _leader(src, dst, tsrc, tdst, params, loff, r, h)
    rho = 0.0
    et2 = 0.0
    el2 = 0.0
    m = src.shape[0] - 1
    for k in prange(n_blocks):
        a, b, c, d, e = _followers(src, dst, tsrc, params, indptr, indices, a0, r, ra, h, first,
                                   1 + k * m // n_blocks, 1 + (k + 1) * m // n_blocks)
        rho = max(rho, a)
        et2 = max(et2, b)
        el2 = max(el2, c)
        umax = max(umax, d)
        bad = max(bad, e)
    return rho, et2, el2, umax, bad


@njit(**_OPT)
def _pass_serial(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r, ra, h, first):
    """:func:`_pass_parallel`, the agents in turn (small swarms, each ensemble member)."""
    umax, bad = _leader(src, dst, tsrc, tdst, params, loff, r, h)
    rho, et2, el2, u, b = _followers(src, dst, tsrc, params, indptr, indices, a0, r, ra, h, first,
                                     1, src.shape[0])
    return rho, et2, el2, max(umax, u), max(bad, b)


@njit(**_OPT)
def _time_loop(sa, sb, ta, tb, params, loff, indptr, indices, a0, r, ra, dt, rho_scale, tol2,
               max_sub, n_steps, n_blocks, res):
    """The whole run of one swarm: outer steps 0..n_steps with the sub-step rule (``res`` out),
    each pass :func:`_pass_parallel` over ``n_blocks`` blocks, or :func:`_pass_serial` if
    ``n_blocks`` is 0. Step ``n_steps`` is evaluated with
    h = 0 (its diagnostics, no advance)."""
    cur = 0
    n_sub = 1
    for k in range(n_steps + 1):
        final = k == n_steps
        sub = 0
        while sub < n_sub:
            if cur == 0:
                src, dst, tsrc, tdst = sa, sb, ta, tb
            else:
                src, dst, tsrc, tdst = sb, sa, tb, ta
            h = 0.0 if final else dt / n_sub
            first = sub == 0
            if n_blocks > 0:
                rho, et2, el2, umax, bad = _pass_parallel(src, dst, tsrc, tdst, params, loff,
                                                          indptr, indices, a0, r, ra, h, first,
                                                          n_blocks)
            else:
                rho, et2, el2, umax, bad = _pass_serial(src, dst, tsrc, tdst, params, loff,
                                                        indptr, indices, a0, r, ra, h, first)
            res[R_PEAK_U] = max(res[R_PEAK_U], umax)
            if first:
                if et2 > tol2:
                    res[R_LAST_T] = k
                if el2 > tol2:
                    res[R_LAST_L] = k
                if not final:
                    need = max(1.0, math.ceil(rho * rho_scale))
                    if not need <= max_sub:  # NaN too
                        res[R_FAIL] = 2.0
                        res[R_FAIL_STEP] = k
                        res[R_PARITY] = cur
                        return
                    if int(need) != n_sub:
                        n_sub = int(need)
                        continue  # redo the step from the untouched src
                    res[R_SUB_TOTAL] += need
                    res[R_SUB_MAX] = max(res[R_SUB_MAX], need)
            if bad != 0.0:
                res[R_FAIL] = 1.0
                res[R_FAIL_STEP] = k
                res[R_PARITY] = cur
                return
            if final:
                break
            cur = 1 - cur
            sub += 1
    res[R_PARITY] = cur



@njit(parallel=True, **_OPT)
def _ensemble(sa, sb, ta, tb, params, loff, indptr, indices, a0, r, ra, dt, rho_scale, tol2,
              max_sub, n_steps, res):
    """Every member of a batch, ``prange`` over members, each member's time loop serial."""
    for b in prange(sa.shape[0]):
        _time_loop(sa[b], sb[b], ta[b], tb[b], params[b], loff[b], indptr, indices, a0, r, ra, dt,
                   rho_scale, tol2, max_sub, n_steps, 0, res[b])


def run_peer(pb: Problem) -> dict:
    """Run a problem (explicit scheme) on the Numba peer.

    Parameters
    ----------
    pb : Problem
        Any batch size B; the explicit scheme only, no communication or other feature (the
        plain step of docs/model.md).

    Returns
    -------
    dict
        ``final_state`` (B, N, 20), ``final_target`` (B, 6) and, per member (arrays of length B),
        ``last_exceed_target``, ``last_exceed_leader`` (outer steps, -1 if never),
        ``peak_abs_u``, ``substeps_total``, ``substeps_max``.

    Raises
    ------
    SimulationError
        If a state becomes non-finite or the sub-step rule asks for more than ``max_substeps``.
    """
    if pb.scheme != "explicit":
        raise ConfigError(["--peer numba: the peer implements the explicit scheme only"])
    sa = np.ascontiguousarray(pb.state0, dtype=np.float64).copy()
    sb = sa.copy()
    ta = np.ascontiguousarray(pb.target0, dtype=np.float64).copy()
    tb = ta.copy()
    params = np.ascontiguousarray(pb.params, dtype=np.float64)
    loff = np.ascontiguousarray(pb.leader_offset, dtype=np.float64)
    indices = pb.indices if pb.indices.size else np.zeros(1, dtype=np.int32)
    res = np.zeros((pb.batch, N_RESULT))
    res[:, R_LAST_T] = res[:, R_LAST_L] = -1.0
    rho_scale = pb.dt * pb.row_abs_sum_max / pb.substep_limit
    args = (np.ascontiguousarray(pb.indptr, dtype=np.int32), np.ascontiguousarray(indices, dtype=np.int32),
            np.ascontiguousarray(pb.a0, dtype=np.float64), float(pb.r),
            float(pb.leader_r_sign * pb.r), float(pb.dt), rho_scale, float(pb.settle_tol)**2,
            float(pb.max_substeps), int(pb.n_steps))
    with warnings.catch_warnings():  # the serial pass's parallel=True has no prange to convert
        warnings.simplefilter("ignore", NumbaPerformanceWarning)
        if pb.batch == 1:
            blocks = 0  # serial
            if pb.n_agents >= PARALLEL_MIN_AGENTS:
                blocks = min(pb.n_followers, CHUNKS_PER_THREAD * numba.get_num_threads())
            _time_loop(sa[0], sb[0], ta[0], tb[0], params[0], loff[0], *args, blocks, res[0])
        else:
            _ensemble(sa, sb, ta, tb, params, loff, *args, res)
    fail = np.nonzero(res[:, R_FAIL])[0]
    if fail.size:
        b = int(fail[0])
        why = "non-finite state" if res[b, R_FAIL] == 1.0 else "more sub-steps than max_substeps"
        raise SimulationError(f"Numba peer: {why} at step {int(res[b, R_FAIL_STEP])} (member {b})")
    par = res[:, R_PARITY].astype(int)
    return {
        "final_state": np.stack([(sa, sb)[p][b] for b, p in enumerate(par)]),
        "final_target": np.stack([(ta, tb)[p][b] for b, p in enumerate(par)]),
        "last_exceed_target": res[:, R_LAST_T].astype(np.int64),
        "last_exceed_leader": res[:, R_LAST_L].astype(np.int64),
        "peak_abs_u": res[:, R_PEAK_U].copy(),
        "substeps_total": res[:, R_SUB_TOTAL].astype(np.int64),
        "substeps_max": res[:, R_SUB_MAX].astype(np.int64),
    }


def numba_version() -> str:
    """The Numba version the peer runs on."""
    return str(numba.__version__)
