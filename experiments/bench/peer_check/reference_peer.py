"""An independent reference peer: the explicit step of the closed loop, hand-written in Numba.

Written from the paper's equations (1)-(4), (9), (16), (18)-(21) and docs/model.md ("The closed
loop", "Errata", "The discrete schemes", "Metrics"), not from ``ti_encircle/bench/peer_numba.py``
or the engine's kernels: it is the yardstick the bench's peer (``ti-encircle bench --peer
numba``) is checked against (``compare.py``), the "carefully written Numba step" of issue 31.

Only the inputs come from ti_encircle: the :class:`~ti_encircle.problem.build.Problem` arrays
(initial states, per-agent gains, CSR rows of the follower graph, pinning gains, dt, the
sub-step limits). The layout here is its own: each member's state is a (20, N) array, one
contiguous row per quantity (struct of arrays), transposed in and out once per run.

The step (explicit Euler; every derivative from the state at the start of the (sub-)step):

* follower i: one loop over its CSR row accumulates the twelve sums
  ``z = sum_j a_ij (o_i - o_j) + a_i0 (o_i - ref)`` of (9) (ref: the target) and (16) (ref: the
  leader), then the observer update ``o + h (drift - g sig^2(z) - g' sign(z))`` with the drifts
  (phi_v, phi_a, -r phi_a) and (v^, a^, -r a^) (erratum 2; +r if the printed form is asked for),
  the errors (19) with the slot rotated by 2 pi i / N, the surface (20), the control (21) and the
  dynamics (4), all in the same pass over the agents;
* the leader: errors (18) against its slot, (20), (21), (3); the target: (2), no input;
* sub-steps: ``n_k = max(1, ceil(dt rho rowsum / limit))`` with ``rho = max 2 g |z|`` over
  every follower, observer, level and coordinate, from the state at step k; the previous
  step's n is tried first and the step redone from the untouched state if the rule asks for
  another; more than ``max_substeps`` stops the run;
* diagnostics at every step: the last step at which max_i max_level |observer error|^2 exceeds
  tol^2 (target and leader observers), the peak |u| (largest component) over every (sub-)step,
  and a non-finite or overflowed value anywhere stops the run.

One swarm: ``prange`` over agents each (sub-)step (from ``PARALLEL_FROM`` agents; smaller swarms
run the same function compiled serially). An ensemble: ``prange`` over members, each member's
time loop serial. fastmath is off everywhere.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

#: Single swarms of at least this many agents run each (sub-)step in parallel over agents.
PARALLEL_FROM = 512
#: Rows of the (20, N) state: position, velocity, acceleration (x, y each), the target observer
#: (9) (phi_p, phi_v, phi_a), the leader observer (16) (p^, v^, a^), the integral of (20).
P, V, A, PHI, HAT, INT = 0, 2, 4, 6, 12, 18
#: Columns of the per-agent gains (the Problem's layout): alpha, beta, gamma, kappa (3 levels
#: each), k1, k2, k3, sigma, cos and sin of 2 pi i / N.
G_ALPHA, G_BETA, G_GAMMA, G_KAPPA, G_K1, G_K2, G_K3, G_SIGMA, G_COS, G_SIN = (
    0, 3, 6, 9, 12, 13, 14, 15, 16, 17)
BIG = 1.0e300


@njit(inline="always")
def sign(x):
    """sign(x) with sign(0) = 0."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


def _substep(S, D, T, TD, G, indptr, indices, a0, loff, r, r_hat, h):
    """One explicit Euler (sub-)step of a member, state S (20, N) -> D, target T (6,) -> TD.

    Returns (rho, et2, el2, umax, bad): max 2 g |z|, the largest squared target- and
    leader-observer errors (of S), the largest |u| component, and 1.0 if a value written is
    non-finite or beyond 1e300 (else 0.0).
    """
    n = S.shape[1]
    rho = 0.0
    et2 = 0.0
    el2 = 0.0
    umax = 0.0
    bad = 0.0
    for i in prange(n):
        written = 0.0  # the sum of every value this agent writes (non-finite if one is)
        rho_i = 0.0
        et2_i = 0.0
        el2_i = 0.0
        u_i = 0.0
        if i == 0:
            # (18): the leader against its slot; (20), (21), (3)
            for c in range(2):
                ep = S[P + c, 0] - T[c] - loff[c]
                ev = S[V + c, 0] - T[2 + c]
                ea = S[A + c, 0] - T[4 + c]
                w = G[0, G_K3] * ea + G[0, G_K2] * ev + G[0, G_K1] * ep
                u = ea - w / r - G[0, G_SIGMA] / r * sign(ea + S[INT + c, 0])
                u_i = max(u_i, abs(u))
                D[P + c, 0] = S[P + c, 0] + h * S[V + c, 0]
                D[V + c, 0] = S[V + c, 0] + h * S[A + c, 0]
                D[A + c, 0] = S[A + c, 0] + h * (r * u - r * S[A + c, 0])
                D[INT + c, 0] = S[INT + c, 0] + h * w
                # (2): the target, no input
                TD[c] = T[c] + h * T[2 + c]
                TD[2 + c] = T[2 + c] + h * T[4 + c]
                TD[4 + c] = T[4 + c] + h * (-r * T[4 + c])
                written += (D[P + c, 0] + D[V + c, 0] + D[A + c, 0] + D[INT + c, 0]
                            + TD[c] + TD[2 + c] + TD[4 + c])
        else:
            q = i - 1
            # neighbour sums of (9) (rows PHI..PHI+5) and (16) (rows HAT..HAT+5), one CSR pass
            tp0 = tp1 = tv0 = tv1 = ta0 = ta1 = 0.0
            lp0 = lp1 = lv0 = lv1 = la0 = la1 = 0.0
            for e in range(indptr[q], indptr[q + 1]):
                j = indices[e] + 1
                tp0 += S[PHI, i] - S[PHI, j]
                tp1 += S[PHI + 1, i] - S[PHI + 1, j]
                tv0 += S[PHI + 2, i] - S[PHI + 2, j]
                tv1 += S[PHI + 3, i] - S[PHI + 3, j]
                ta0 += S[PHI + 4, i] - S[PHI + 4, j]
                ta1 += S[PHI + 5, i] - S[PHI + 5, j]
                lp0 += S[HAT, i] - S[HAT, j]
                lp1 += S[HAT + 1, i] - S[HAT + 1, j]
                lv0 += S[HAT + 2, i] - S[HAT + 2, j]
                lv1 += S[HAT + 3, i] - S[HAT + 3, j]
                la0 += S[HAT + 4, i] - S[HAT + 4, j]
                la1 += S[HAT + 5, i] - S[HAT + 5, j]
            b = a0[q]
            tp0 += b * (S[PHI, i] - T[0])
            tp1 += b * (S[PHI + 1, i] - T[1])
            tv0 += b * (S[PHI + 2, i] - T[2])
            tv1 += b * (S[PHI + 3, i] - T[3])
            ta0 += b * (S[PHI + 4, i] - T[4])
            ta1 += b * (S[PHI + 5, i] - T[5])
            lp0 += b * (S[HAT, i] - S[P, 0])
            lp1 += b * (S[HAT + 1, i] - S[P + 1, 0])
            lv0 += b * (S[HAT + 2, i] - S[V, 0])
            lv1 += b * (S[HAT + 3, i] - S[V + 1, 0])
            la0 += b * (S[HAT + 4, i] - S[A, 0])
            la1 += b * (S[HAT + 5, i] - S[A + 1, 0])
            ga, gv, gg = G[i, G_ALPHA], G[i, G_ALPHA + 1], G[i, G_ALPHA + 2]
            ka, kv, kg = G[i, G_GAMMA], G[i, G_GAMMA + 1], G[i, G_GAMMA + 2]
            rho_i = max(2.0 * ga * max(abs(tp0), abs(tp1)), 2.0 * gv * max(abs(tv0), abs(tv1)),
                        2.0 * gg * max(abs(ta0), abs(ta1)), 2.0 * ka * max(abs(lp0), abs(lp1)),
                        2.0 * kv * max(abs(lv0), abs(lv1)), 2.0 * kg * max(abs(la0), abs(la1)))
            # observer errors of the state S (the metric of docs/model.md)
            for lvl in range(3):
                dx = S[PHI + 2 * lvl, i] - T[2 * lvl]
                dy = S[PHI + 2 * lvl + 1, i] - T[2 * lvl + 1]
                et2_i = max(et2_i, dx * dx + dy * dy)
                dx = S[HAT + 2 * lvl, i] - S[2 * lvl, 0]
                dy = S[HAT + 2 * lvl + 1, i] - S[2 * lvl + 1, 0]
                el2_i = max(el2_i, dx * dx + dy * dy)
            # (19): e_l = x_l - phi_l - R_i (hat_l - phi_l), then (20), (21), (4)
            co = G[i, G_COS]
            si = G[i, G_SIN]
            dxp = S[HAT, i] - S[PHI, i]  # the leader's offset from the target, as estimated
            dyp = S[HAT + 1, i] - S[PHI + 1, i]
            dxv = S[HAT + 2, i] - S[PHI + 2, i]
            dyv = S[HAT + 3, i] - S[PHI + 3, i]
            dxa = S[HAT + 4, i] - S[PHI + 4, i]
            dya = S[HAT + 5, i] - S[PHI + 5, i]
            for c in range(2):
                ep = S[P + c, i] - S[PHI + c, i]
                ev = S[V + c, i] - S[PHI + 2 + c, i]
                ea = S[A + c, i] - S[PHI + 4 + c, i]
                if c == 0:  # minus R_i times that offset, component c
                    ep -= co * dxp - si * dyp
                    ev -= co * dxv - si * dyv
                    ea -= co * dxa - si * dya
                else:
                    ep -= si * dxp + co * dyp
                    ev -= si * dxv + co * dyv
                    ea -= si * dxa + co * dya
                w = G[i, G_K3] * ea + G[i, G_K2] * ev + G[i, G_K1] * ep
                u = ea - w / r - G[i, G_SIGMA] / r * sign(ea + S[INT + c, i])
                u_i = max(u_i, abs(u))
                D[P + c, i] = S[P + c, i] + h * S[V + c, i]
                D[V + c, i] = S[V + c, i] + h * S[A + c, i]
                D[A + c, i] = S[A + c, i] + h * (r * u - r * S[A + c, i])
                D[INT + c, i] = S[INT + c, i] + h * w
                written += D[P + c, i] + D[V + c, i] + D[A + c, i] + D[INT + c, i]
            # (9) and (16): drift - g sig^2(z) - g' sign(z), sig^2(z) = z |z|
            ba, bv, bg = G[i, G_BETA], G[i, G_BETA + 1], G[i, G_BETA + 2]
            qa, qv, qg = G[i, G_KAPPA], G[i, G_KAPPA + 1], G[i, G_KAPPA + 2]
            o = S[:, i]
            d0 = o[PHI] + h * (o[PHI + 2] - ga * tp0 * abs(tp0) - ba * sign(tp0))
            d1 = o[PHI + 1] + h * (o[PHI + 3] - ga * tp1 * abs(tp1) - ba * sign(tp1))
            d2 = o[PHI + 2] + h * (o[PHI + 4] - gv * tv0 * abs(tv0) - bv * sign(tv0))
            d3 = o[PHI + 3] + h * (o[PHI + 5] - gv * tv1 * abs(tv1) - bv * sign(tv1))
            d4 = o[PHI + 4] + h * (-r * o[PHI + 4] - gg * ta0 * abs(ta0) - bg * sign(ta0))
            d5 = o[PHI + 5] + h * (-r * o[PHI + 5] - gg * ta1 * abs(ta1) - bg * sign(ta1))
            d6 = o[HAT] + h * (o[HAT + 2] - ka * lp0 * abs(lp0) - qa * sign(lp0))
            d7 = o[HAT + 1] + h * (o[HAT + 3] - ka * lp1 * abs(lp1) - qa * sign(lp1))
            d8 = o[HAT + 2] + h * (o[HAT + 4] - kv * lv0 * abs(lv0) - qv * sign(lv0))
            d9 = o[HAT + 3] + h * (o[HAT + 5] - kv * lv1 * abs(lv1) - qv * sign(lv1))
            d10 = o[HAT + 4] + h * (r_hat * o[HAT + 4] - kg * la0 * abs(la0) - qg * sign(la0))
            d11 = o[HAT + 5] + h * (r_hat * o[HAT + 5] - kg * la1 * abs(la1) - qg * sign(la1))
            D[PHI, i] = d0
            D[PHI + 1, i] = d1
            D[PHI + 2, i] = d2
            D[PHI + 3, i] = d3
            D[PHI + 4, i] = d4
            D[PHI + 5, i] = d5
            D[HAT, i] = d6
            D[HAT + 1, i] = d7
            D[HAT + 2, i] = d8
            D[HAT + 3, i] = d9
            D[HAT + 4, i] = d10
            D[HAT + 5, i] = d11
            written += d0 + d1 + d2 + d3 + d4 + d5 + d6 + d7 + d8 + d9 + d10 + d11
        rho = max(rho, rho_i)  # the reductions over agents
        et2 = max(et2, et2_i)
        el2 = max(el2, el2_i)
        umax = max(umax, u_i)
        bad = max(bad, 0.0 if abs(written) <= BIG else 1.0)
    return rho, et2, el2, umax, bad


substep_parallel = njit(parallel=True, error_model="numpy", fastmath=False)(_substep)
substep_serial = njit(error_model="numpy", fastmath=False)(_substep)


def _run_member(S, D, T, TD, G, indptr, indices, a0, loff, r, r_hat, dt, rho_to_n, tol2,
                max_sub, n_steps, parallel, out):
    """The time loop of one member. out: (last_t, last_l, peak_u, sub_total, sub_max, fail,
    fail_step, which) with ``which`` 0 if S holds the final state, 1 if D does."""
    n_sub = 1
    for k in range(n_steps + 1):
        h = dt / n_sub if k < n_steps else 0.0
        sub = 0
        while sub < n_sub:
            if parallel:
                rho, et2, el2, umax, bad = substep_parallel(S, D, T, TD, G, indptr, indices, a0,
                                                            loff, r, r_hat, h)
            else:
                rho, et2, el2, umax, bad = substep_serial(S, D, T, TD, G, indptr, indices, a0,
                                                          loff, r, r_hat, h)
            out[2] = max(out[2], umax)
            if sub == 0:
                if et2 > tol2:
                    out[0] = k
                if el2 > tol2:
                    out[1] = k
                if k < n_steps:
                    n_new = max(1.0, np.ceil(rho * rho_to_n))
                    if n_new > max_sub or n_new != n_new:
                        out[5] = 2.0
                        out[6] = k
                        return
                    if n_new != n_sub:  # the guess was wrong: again from S, untouched
                        n_sub = int(n_new)
                        h = dt / n_sub
                        continue
                    out[3] += n_new
                    out[4] = max(out[4], n_new)
            if bad != 0.0:
                out[5] = 1.0
                out[6] = k
                return
            if k == n_steps:
                break
            S, D = D, S
            T, TD = TD, T
            out[7] = 1.0 - out[7]
            sub += 1


run_member = njit(error_model="numpy", fastmath=False)(_run_member)


@njit(parallel=True, error_model="numpy", fastmath=False)
def run_members(S, D, T, TD, G, indptr, indices, a0, loff, r, r_hat, dt, rho_to_n, tol2, max_sub,
                n_steps, out):
    """Every member: prange over members, each one's time loop serial."""
    for b in prange(S.shape[0]):
        run_member(S[b], D[b], T[b], TD[b], G[b], indptr, indices, a0, loff[b], r, r_hat, dt,
                   rho_to_n, tol2, max_sub, n_steps, False, out[b])


def run_reference(pb) -> dict:
    """Run a Problem (explicit scheme, no features) on the reference peer.

    Returns ``final_state`` (B, N, 20) in the Problem's layout, ``final_target`` (B, 6) and per
    member ``last_exceed_target``, ``last_exceed_leader`` (steps, -1 if never), ``peak_abs_u``,
    ``substeps_total``, ``substeps_max``; raises RuntimeError on a non-finite state or too many
    sub-steps.
    """
    S = np.ascontiguousarray(np.transpose(pb.state0, (0, 2, 1)), dtype=np.float64)
    D = S.copy()
    T = np.array(pb.target0, dtype=np.float64)
    TD = T.copy()
    G = np.ascontiguousarray(pb.params, dtype=np.float64)
    loff = np.ascontiguousarray(pb.leader_offset, dtype=np.float64)
    indptr = np.ascontiguousarray(pb.indptr, dtype=np.int64)
    indices = np.ascontiguousarray(pb.indices if pb.indices.size else np.zeros(1), dtype=np.int64)
    a0 = np.ascontiguousarray(pb.a0, dtype=np.float64)
    out = np.zeros((pb.batch, 8))
    out[:, 0] = out[:, 1] = -1.0
    args = (indptr, indices, a0)
    rest = (float(pb.r), float(pb.leader_r_sign * pb.r), float(pb.dt),
            pb.dt * pb.row_abs_sum_max / pb.substep_limit, float(pb.settle_tol) ** 2,
            float(pb.max_substeps), int(pb.n_steps))
    if pb.batch == 1:
        run_member(S[0], D[0], T[0], TD[0], G[0], *args, loff[0], *rest,
                   pb.n_agents >= PARALLEL_FROM, out[0])
    else:
        run_members(S, D, T, TD, G, *args, loff, *rest, out)
    if np.any(out[:, 5]):
        b = int(np.nonzero(out[:, 5])[0][0])
        why = "non-finite state" if out[b, 5] == 1.0 else "more sub-steps than max_substeps"
        raise RuntimeError(f"reference peer: {why} at step {int(out[b, 6])} (member {b})")
    final = np.where(out[:, 7, None, None] == 1.0, D, S)  # the buffer holding each final state
    final_t = np.where(out[:, 7, None] == 1.0, TD, T)
    return {
        "final_state": np.ascontiguousarray(np.transpose(final, (0, 2, 1))),
        "final_target": final_t,
        "last_exceed_target": out[:, 0].astype(np.int64),
        "last_exceed_leader": out[:, 1].astype(np.int64),
        "peak_abs_u": out[:, 2].copy(),
        "substeps_total": out[:, 3].astype(np.int64),
        "substeps_max": out[:, 4].astype(np.int64),
    }
