"""An independent Numba implementation of the explicit step: the bench's peer (``--peer numba``).

It exists to keep the Taichi engine honest: ``ti-encircle bench --peer numba`` times it side by
side with the engine on the same :class:`~ti_encircle.problem.build.Problem`. It shares the
``Problem`` arrays (the inputs) and the column layout of :mod:`ti_encircle.problem.build` with the
engine, and no step code: it is written here from the paper's equations and docs/model.md's
"The discrete schemes", the way a user would write it by hand in Numba:

* one swarm: the whole time loop in one ``@njit`` function; each (sub-)step is a ``prange`` over
  chunks of agents (each chunk reduces its own maxima, a serial loop merges the chunks), so both
  cores work on every step. Swarms below :data:`PARALLEL_MIN_AGENTS` agents run a serial pass
  (a parallel region per step costs more than it saves there).
* an ensemble: ``prange`` over members, each member's time loop serial.

The same per-step diagnostics as the engine: the last steps at which the squared target- and
leader-observer errors exceed the tolerance (settling), the peak |u| of (21), the sub-step rule
``n_k = max(1, ceil(dt rho rowsum / limit))`` with its redo of a step whose guess was wrong, and
the finiteness of every value written. No time series is recorded (the bench times the step).

Numba is an optional extra (``pip install 'ti_encircle[numba]'``); importing this module without
it raises :class:`~ti_encircle.errors.ConfigError` saying so.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError, SimulationError
from ..problem.build import BETA, COS, INTEGRAL, K1, K2, K3, PHI, PSI, SIGMA, SIN, Problem

try:
    import numba
    from numba import njit, prange
except ImportError:  # pragma: no cover - exercised only where the extra is missing
    raise ConfigError(["--peer numba: Numba is not installed; install the optional extra with "
                       "pip install 'ti_encircle[numba]' (or pip install numba)"]) from None

#: Swarms of at least this many agents run each step's pass in parallel over chunks of agents.
PARALLEL_MIN_AGENTS = 2_000
#: Agents per parallel chunk (one set of maxima per chunk).
CHUNK = 1024
#: A written value beyond this magnitude counts as overflowed (as in the engine).
OVERFLOW = 1.0e300
# indices of the peer's result vector
R_LAST_T, R_LAST_L, R_PEAK_U, R_SUB_TOTAL, R_SUB_MAX, R_FAIL, R_FAIL_STEP, R_PARITY = range(8)
N_RESULT = 8


@njit(error_model="numpy")
def _sgn(x):
    """sign(x), sign(0) = 0, without a branch (the sign of a chattering z is unpredictable)."""
    return (1.0 if x > 0.0 else 0.0) - (1.0 if x < 0.0 else 0.0)


@njit(error_model="numpy")
def _column(src, dst, indices, lo, hi, pin, i, col, ref, g_sig, g_sgn, drift, h):
    """One observer column of follower i ((9) or (16)): z = sum_j a_ij (o_i - o_j) + a_i0 (o_i -
    ref), o' = drift - g_sig sig^2(z) - g_sgn sign(z). Writes dst; returns (new value, 2 g |z|)."""
    oi = src[i, col]
    zc = 0.0
    for e in range(lo, hi):
        zc += oi - src[indices[e] + 1, col]
    zc += pin * (oi - ref)
    new = oi + h * (drift - g_sig * zc * abs(zc) - g_sgn * _sgn(zc))
    dst[i, col] = new
    return new, 2.0 * g_sig * abs(zc)


@njit(error_model="numpy")
def _dynamics(src, dst, params, i, c, ep, ev, ea, r, h):
    """Sliding surface (20), control (21) and explicit Euler of (1), (3), (4) for coordinate c of
    agent i; returns (|u|, sum of the values written)."""
    w = params[i, K3] * ea + params[i, K2] * ev + params[i, K1] * ep
    integral = src[i, INTEGRAL + c]
    u = ea - w / r - params[i, SIGMA] / r * _sgn(ea + integral)
    p = src[i, c]
    v = src[i, 2 + c]
    a = src[i, 4 + c]
    n_p = p + h * v
    n_v = v + h * a
    n_a = a + h * (-r * a + r * u)
    n_i = integral + h * w
    dst[i, c] = n_p
    dst[i, 2 + c] = n_v
    dst[i, 4 + c] = n_a
    dst[i, INTEGRAL + c] = n_i
    return abs(u), n_p + n_v + n_a + n_i


@njit(error_model="numpy")
def _agent(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r, r_sign, h, i, first):
    """One explicit Euler (sub-)step of agent i from ``src`` to ``dst`` (the leader, i = 0, also
    advances the target). Returns (rho_i, et2_i, el2_i, |u_i|_inf, bad_i)."""
    rho = 0.0
    et2 = 0.0
    el2 = 0.0
    total = 0.0
    if i == 0:  # (18): the leader's offset from the target less its slot l (cos, sin) theta0
        ex = (src[0, 0] - tsrc[0] - loff[0], src[0, 2] - tsrc[2], src[0, 4] - tsrc[4])
        ey = (src[0, 1] - tsrc[1] - loff[1], src[0, 3] - tsrc[3], src[0, 5] - tsrc[5])
        for c in range(2):  # the target (2): no input
            tdst[c] = tsrc[c] + h * tsrc[2 + c]
            tdst[2 + c] = tsrc[2 + c] + h * tsrc[4 + c]
            tdst[4 + c] = tsrc[4 + c] - h * r * tsrc[4 + c]
            total += tdst[c] + tdst[2 + c] + tdst[4 + c]
    else:
        q = i - 1
        pin = a0[q]
        lo = indptr[q]
        hi = indptr[q + 1]
        # observers (9) on columns PHI.., (16) on PSI..: the acceleration level drifts with -r o_a
        # ((16): r_sign r, -1 unless the printed +r is asked for)
        ra = r_sign * r
        for c in range(2):
            t0, k0 = _column(src, dst, indices, lo, hi, pin, i, PHI + c, tsrc[c],
                             params[i, 0], params[i, BETA], src[i, PHI + 2 + c], h)
            t1, k1 = _column(src, dst, indices, lo, hi, pin, i, PHI + 2 + c, tsrc[2 + c],
                             params[i, 1], params[i, BETA + 1], src[i, PHI + 4 + c], h)
            t2, k2 = _column(src, dst, indices, lo, hi, pin, i, PHI + 4 + c, tsrc[4 + c],
                             params[i, 2], params[i, BETA + 2], -r * src[i, PHI + 4 + c], h)
            l0, m0 = _column(src, dst, indices, lo, hi, pin, i, PSI + c, src[0, c],
                             params[i, 6], params[i, 6 + BETA], src[i, PSI + 2 + c], h)
            l1, m1 = _column(src, dst, indices, lo, hi, pin, i, PSI + 2 + c, src[0, 2 + c],
                             params[i, 7], params[i, 6 + BETA + 1], src[i, PSI + 4 + c], h)
            l2, m2 = _column(src, dst, indices, lo, hi, pin, i, PSI + 4 + c, src[0, 4 + c],
                             params[i, 8], params[i, 6 + BETA + 2], ra * src[i, PSI + 4 + c], h)
            total += t0 + t1 + t2 + l0 + l1 + l2
            rho = max(rho, k0, k1, k2, m0, m1, m2)  # stiffness: max of 2 g |z|
        if first:  # squared observer errors, max over the levels
            for lvl in range(3):
                dx = src[i, PHI + 2 * lvl] - tsrc[2 * lvl]
                dy = src[i, PHI + 2 * lvl + 1] - tsrc[2 * lvl + 1]
                et2 = max(et2, dx * dx + dy * dy)
                dx = src[i, PSI + 2 * lvl] - src[0, 2 * lvl]
                dy = src[i, PSI + 2 * lvl + 1] - src[0, 2 * lvl + 1]
                el2 = max(el2, dx * dx + dy * dy)
        # (19): the slot is the leader's offset from the target, both from the follower's own
        # observers, rotated by 2 pi i / N
        co = params[i, COS]
        si = params[i, SIN]
        dx0 = src[i, PSI] - src[i, PHI]
        dy0 = src[i, PSI + 1] - src[i, PHI + 1]
        dx1 = src[i, PSI + 2] - src[i, PHI + 2]
        dy1 = src[i, PSI + 3] - src[i, PHI + 3]
        dx2 = src[i, PSI + 4] - src[i, PHI + 4]
        dy2 = src[i, PSI + 5] - src[i, PHI + 5]
        ex = (src[i, 0] - src[i, PHI] - (co * dx0 - si * dy0),
              src[i, 2] - src[i, PHI + 2] - (co * dx1 - si * dy1),
              src[i, 4] - src[i, PHI + 4] - (co * dx2 - si * dy2))
        ey = (src[i, 1] - src[i, PHI + 1] - (si * dx0 + co * dy0),
              src[i, 3] - src[i, PHI + 3] - (si * dx1 + co * dy1),
              src[i, 5] - src[i, PHI + 5] - (si * dx2 + co * dy2))
    ux, sx = _dynamics(src, dst, params, i, 0, ex[0], ex[1], ex[2], r, h)
    uy, sy = _dynamics(src, dst, params, i, 1, ey[0], ey[1], ey[2], r, h)
    total += sx + sy
    bad = 0 if abs(total) <= OVERFLOW else 1
    return rho, et2, el2, max(ux, uy), bad


@njit(error_model="numpy")
def _pass_serial(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r, r_sign, h, first, out):
    """One (sub-)step of every agent in turn; out = (rho, et2, el2, umax, bad)."""
    rho = et2 = el2 = umax = 0.0
    bad = 0
    for i in range(src.shape[0]):
        a, b, c, d, e = _agent(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r, r_sign,
                               h, i, first)
        rho = max(rho, a)
        et2 = max(et2, b)
        el2 = max(el2, c)
        umax = max(umax, d)
        bad |= e
    out[0], out[1], out[2], out[3], out[4] = rho, et2, el2, umax, float(bad)


@njit(parallel=True, error_model="numpy")
def _pass_parallel(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r, r_sign, h, first,
                   out, part):
    """One (sub-)step of every agent, ``prange`` over chunks of :data:`CHUNK` agents."""
    n = src.shape[0]
    n_chunks = part.shape[0]
    for k in prange(n_chunks):
        rho = et2 = el2 = umax = 0.0
        bad = 0
        for i in range(k * CHUNK, min(n, (k + 1) * CHUNK)):
            a, b, c, d, e = _agent(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r,
                                   r_sign, h, i, first)
            rho = max(rho, a)
            et2 = max(et2, b)
            el2 = max(el2, c)
            umax = max(umax, d)
            bad |= e
        part[k, 0], part[k, 1], part[k, 2], part[k, 3], part[k, 4] = rho, et2, el2, umax, float(bad)
    for c in range(5):
        out[c] = 0.0
    for k in range(n_chunks):
        for c in range(5):
            out[c] = max(out[c], part[k, c])


@njit(error_model="numpy")
def _time_loop(sa, sb, ta, tb, params, loff, indptr, indices, a0, r, r_sign, dt, rho_scale, rowsum,
               tol2, max_sub, n_steps, parallel, res):
    """The whole run of one swarm: outer steps 0..n_steps with the sub-step rule (``res`` out)."""
    out = np.zeros(5)
    part = np.zeros(((sa.shape[0] + CHUNK - 1) // CHUNK, 5))
    cur = 0
    n_sub = 1
    for k in range(n_steps + 1):
        final = k == n_steps
        sub = 0
        while sub < n_sub:
            src, dst = (sa, sb) if cur == 0 else (sb, sa)
            tsrc, tdst = (ta, tb) if cur == 0 else (tb, ta)
            h = 0.0 if final else dt / n_sub
            first = sub == 0
            if parallel:
                _pass_parallel(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r, r_sign,
                               h, first, out, part)
            else:
                _pass_serial(src, dst, tsrc, tdst, params, loff, indptr, indices, a0, r, r_sign,
                             h, first, out)
            res[R_PEAK_U] = max(res[R_PEAK_U], out[3])
            if first:
                if out[1] > tol2:
                    res[R_LAST_T] = k
                if out[2] > tol2:
                    res[R_LAST_L] = k
                if not final:
                    need = max(1.0, math.ceil(out[0] * rho_scale))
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
            if out[4] != 0.0:
                res[R_FAIL] = 1.0
                res[R_FAIL_STEP] = k
                res[R_PARITY] = cur
                return
            if final:
                break
            cur = 1 - cur
            sub += 1
    res[R_PARITY] = cur


@njit(parallel=True, error_model="numpy")
def _ensemble(sa, sb, ta, tb, params, loff, indptr, indices, a0, r, r_sign, dt, rho_scale, rowsum,
              tol2, max_sub, n_steps, res):
    """Every member of a batch, ``prange`` over members, each member's time loop serial."""
    for b in prange(sa.shape[0]):
        _time_loop(sa[b], sb[b], ta[b], tb[b], params[b], loff[b], indptr, indices, a0, r, r_sign,
                   dt, rho_scale, rowsum, tol2, max_sub, n_steps, False, res[b])


def run_peer(pb: Problem) -> dict:
    """Run a problem (explicit scheme) on the Numba peer.

    Parameters
    ----------
    pb : Problem
        Any batch size B; the explicit scheme only.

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
    args = (pb.indptr, indices, pb.a0, pb.r, pb.leader_r_sign, pb.dt, rho_scale,
            pb.row_abs_sum_max, pb.settle_tol**2, float(pb.max_substeps), pb.n_steps)
    if pb.batch == 1:
        _time_loop(sa[0], sb[0], ta[0], tb[0], params[0], loff[0], *args,
                   pb.n_agents >= PARALLEL_MIN_AGENTS, res[0])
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
