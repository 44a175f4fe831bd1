"""Tests of the implicit scheme of the NumPy reference (ti_encircle.backends.numpy.implicit).

No Taichi engine, no config or topology modules: Problems are built by hand, as in
tests/test_reference.py (the paper's four followers on a ring 1-2-3-4-1 with follower 1 pinned,
the section 5 gains), plus larger rings and random connected graphs. Checked here: the closed-form
one-follower update, the converged observer inclusion, Jacobi vs coloured Gauss-Seidel, the
sliding-mode projection, the absence of the chattering band, the sweep statistics, and one step
against a naive loop (serial Gauss-Seidel in follower order, as the Taichi kernel does it).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ti_encircle.problem.build import Problem
from ti_encircle.backends.numpy.driver import run_reference
from ti_encircle.backends.numpy.implicit import implicit_step
from ti_encircle.backends.numpy.observer_solve import ObserverSolver, colour_classes
from ti_encircle.backends.numpy.inclusion import local_inclusion_solve
from ti_encircle.backends.numpy.stages import Coefficients as _Coefficients
from ti_encircle.backends.numpy.stages import pinning_matrix, tracking_errors

R_ACT = 5.6956
RING4 = [[1, 3], [0, 2], [1, 3], [0, 2]]  # 0-based neighbours of followers 1..4 (ring 1-2-3-4-1)
FOLLOWERS_P0 = [(4.0, 1.0), (-2.0, -4.0), (1.0, 4.5), (-4.5, -1.5)]
TARGET0 = (0.0, 0.0, 0.5, 0.2, 0.0, 0.0)
L_SLOT, THETA0 = 2.0, math.pi / 5


def ring(m):
    return [[(q - 1) % m, (q + 1) % m] for q in range(m)]


def random_connected(m, extra, seed):
    """A random spanning tree plus ``extra`` random chords, as neighbour lists (0-based)."""
    rng = np.random.default_rng(seed)
    edges = {(int(rng.integers(q)), q) for q in range(1, m)}
    while len(edges) < m - 1 + extra:
        i, j = sorted(int(v) for v in rng.choice(m, 2, replace=False))
        edges.add((i, j))
    nbrs = [[] for _ in range(m)]
    for i, j in edges:
        nbrs[i].append(j)
        nbrs[j].append(i)
    return nbrs


def make_problem(
    *,
    nbrs=RING4,
    pinned=(0,),
    dt=1e-3,
    n_steps=10,
    record_interval=1,
    gains="paper",
    obs_error=0.0,
    seed=0,
    leader_on_slot=False,
    scheme="implicit",
    implicit_tol=1e-12,
    implicit_max_sweeps=1000,
    settle_tol=1e-2,
):
    """A hand-built Problem (B = 1): the paper scenario for the default arguments.

    ``gains="paper"``: alpha = beta = i, gamma = kappa = 0.5 i (section 5); a number: that gain
    everywhere. ``obs_error``: every observer level starts at the truth plus up to that error (m).
    ``leader_on_slot``: the leader starts on its slot with the target's velocity (so it moves
    exactly like the target and its observer is at rest once converged). Followers beyond the
    paper's four start on a circle of radius 5.
    """
    m = len(nbrs)
    n = m + 1
    indptr = np.zeros(m + 1, dtype=np.int32)
    indptr[1:] = np.cumsum([len(v) for v in nbrs])
    indices = np.array([j for v in nbrs for j in sorted(v)], dtype=np.int32)
    a0 = np.zeros(m)
    a0[list(pinned)] = 1.0
    params = np.zeros((1, n, 18))
    i = np.arange(1, n, dtype=np.float64)
    g = i if gains == "paper" else np.full(m, float(gains))
    h = 0.5 * i if gains == "paper" else np.full(m, float(gains))
    params[0, 1:, 0:6] = g[:, None]  # alpha, beta
    params[0, 1:, 6:12] = h[:, None]  # gamma, kappa
    params[0, :, 12:16] = (2.0, 3.0, 5.0, 1.0)  # k1, k2, k3, sigma
    ang = 2 * math.pi * np.arange(n) / n
    params[0, :, 16] = np.cos(ang)
    params[0, :, 17] = np.sin(ang)
    offset = np.array([L_SLOT * math.cos(THETA0), L_SLOT * math.sin(THETA0)])
    target = np.array(TARGET0, dtype=np.float64)
    state0 = np.zeros((1, n, 20))
    if leader_on_slot:
        state0[0, 0, 0:2] = target[0:2] + offset
        state0[0, 0, 2:4] = target[2:4]
    else:
        state0[0, 0, 0:2] = (-3.0, 2.0)
    p0 = list(FOLLOWERS_P0[:m])
    p0 += [(5 * math.cos(2 * math.pi * q / m), 5 * math.sin(2 * math.pi * q / m))
           for q in range(len(p0), m)]
    state0[0, 1:, 0:2] = p0
    if obs_error:
        rng = np.random.default_rng(seed)
        scale = obs_error / math.sqrt(2)
        state0[0, 1:, 6:12] = target + scale * rng.uniform(-1, 1, size=(m, 6))
        state0[0, 1:, 12:18] = state0[0, 0, 0:6] + scale * rng.uniform(-1, 1, size=(m, 6))
    elif leader_on_slot:  # target observer from 0, leader observer exact
        state0[0, 1:, 12:18] = state0[0, 0, 0:6]
    rec = np.arange(0, n_steps + 1, record_interval, dtype=np.int64)
    if rec[-1] != n_steps:
        rec = np.append(rec, n_steps)
    deg = np.diff(indptr)
    return Problem(
        n_followers=m, batch=1, r=R_ACT, dt=dt, n_steps=n_steps, record_steps=rec,
        leader_r_sign=-1.0, substep_limit=0.5, max_substeps=100000, settle_tol=settle_tol,
        indptr=indptr, indices=indices, a0=a0, row_abs_sum_max=float(np.max(2 * deg + a0)),
        params=params, leader_offset=offset[None, :].copy(), state0=state0,
        target0=target[None, :].copy(), l=L_SLOT, theta0=THETA0, scheme=scheme,
        implicit_tol=implicit_tol, implicit_max_sweeps=implicit_max_sweeps,
    )


def make_solver(pb, method="coloured"):
    co = _Coefficients(pb)
    solver = ObserverSolver(pb.indptr, pb.indices, co.a0, co.gain_sig2, co.gain_sign, pb.dt,
                            method, pb.implicit_tol, pb.implicit_max_sweeps)
    return co, solver


def inclusion_residual(o, w, z, h_g1, h_g2, zero_tol):
    """Distance of ``w - o - h g1 z|z|`` to ``h g2 Sgn(z)`` (z within zero_tol counts as 0)."""
    r = w - o - h_g1 * z * np.abs(z)
    signed = np.abs(r - h_g2 * np.sign(z))
    dead = np.maximum(np.abs(r) - h_g2, 0.0)
    return np.where(np.abs(z) <= zero_tol, dead, signed)


# ------------------------------------------------------------------------------------------------
# (a) the closed-form one-follower update
# ------------------------------------------------------------------------------------------------
def test_local_update_solves_the_scalar_inclusion():
    rng = np.random.default_rng(0)
    k, c_ = 400, 12
    d = rng.integers(1, 6, size=(k, 1)).astype(float)
    c = rng.normal(scale=5.0, size=(k, c_))
    h = 1e-2
    h_g1 = h * rng.uniform(0.0, 20.0, size=(k, c_))
    h_g1[::3] = 0.0  # g1 = 0: the quadratic degenerates to a linear equation
    h_g2 = h * rng.uniform(0.0, 5.0, size=(k, c_))
    # w close to c / d puts many entries in the dead zone, far from it outside
    w = c / d + rng.normal(scale=1.0, size=(k, c_)) * np.where(rng.uniform(size=(k, c_)) < 0.4,
                                                               0.02, 3.0)
    w[0, 0] = c[0, 0] / d[0, 0]  # exactly on the consensus value
    o, z = local_inclusion_solve(w, c, d, h_g1, h_g2)
    np.testing.assert_allclose(d * o - c, z, rtol=0, atol=1e-12)  # z is o's residual
    dead = z == 0.0
    assert 0.2 < dead.mean() < 0.8 and np.any(dead & (h_g1 == 0)) and np.any(~dead & (h_g1 == 0))
    # residual o + h (g1 z|z| + g2 zeta) - w with zeta = sign(z) where z != 0 ...
    res = o + h_g1 * z * np.abs(z) + h_g2 * np.sign(z) - w
    np.testing.assert_allclose(res[~dead], 0.0, atol=1e-12)
    # ... and, in the dead zone, the zeta that closes the equation lies in [-1, 1]
    zeta = (w - o)[dead] / h_g2[dead]
    assert np.all(np.abs(zeta) <= 1.0 + 1e-12)
    # outside the dead zone the sign of z is that of q = w - c/d
    assert np.all(np.sign(z[~dead]) == np.sign((w - c / d)[~dead]))


def test_local_update_without_the_sign_term_is_the_quadratic_root():
    d = np.array([[3.0]])
    c = np.array([[1.5]])
    w = np.array([[2.0]])
    h_g1 = np.array([[0.4]])
    o, z = local_inclusion_solve(w, c, d, h_g1, np.zeros((1, 1)))
    # z + d h g1 z|z| = d (w - c/d), z > 0
    a, b = d[0, 0] * h_g1[0, 0], 1.0
    rhs = d[0, 0] * (w[0, 0] - c[0, 0] / d[0, 0])
    assert z[0, 0] == pytest.approx((-b + math.sqrt(b * b + 4 * a * rhs)) / (2 * a), rel=1e-14)
    assert o[0, 0] == pytest.approx((z[0, 0] + c[0, 0]) / d[0, 0], rel=1e-15)


def test_colour_classes_are_a_proper_colouring():
    for nbrs in (ring(20), ring(21), random_connected(40, 30, seed=1)):
        pb = make_problem(nbrs=nbrs)
        classes = colour_classes(pb.indptr, pb.indices)
        allq = np.sort(np.concatenate(classes))
        np.testing.assert_array_equal(allq, np.arange(len(nbrs)))
        for cls in classes:
            members = set(cls.tolist())
            assert all(j not in members for q in cls for j in nbrs[q])
    assert len(colour_classes(make_problem(nbrs=ring(20)).indptr,
                              make_problem(nbrs=ring(20)).indices)) == 2


# ------------------------------------------------------------------------------------------------
# (b) the whole inclusion at convergence
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["coloured", "jacobi"])
@pytest.mark.parametrize("case", ["paper_ring", "random_graph"])
def test_converged_observer_step_satisfies_the_inclusion(method, case):
    if case == "paper_ring":
        pb = make_problem(obs_error=5.0, seed=3, dt=1e-2)
    else:
        pb = make_problem(nbrs=random_connected(30, 25, seed=2), pinned=(0, 7, 19), gains=1.0,
                          obs_error=10.0, seed=4, dt=1e-2)
    co, solver = make_solver(pb, method)
    x, target = pb.state0[0].copy(), pb.target0[0].copy()
    hmat = pinning_matrix(pb.indptr, pb.indices, pb.a0)
    n_dead = n_live = 0
    for _ in range(3):
        x_new, t_new, info = implicit_step(x, target, co, solver, pb.dt)
        assert info["converged"]
        o = x_new[1:, 6:18]
        z = hmat @ o - pb.a0[:, None] * info["ref_new"]
        res = inclusion_residual(o, info["obs_w"], z, pb.dt * co.gain_sig2,
                                 pb.dt * co.gain_sign, zero_tol=1e-9)
        assert res.max() < 1e-10
        n_dead += int(np.sum(np.abs(z) <= 1e-9))
        n_live += int(np.sum(np.abs(z) > 1e-9))
        x, target = x_new, t_new
    assert n_live > 0  # the nonlinear branch is exercised
    if case == "random_graph":
        assert n_dead > 0  # and the dead zone


def test_observers_that_start_exact_stay_exact():
    pb = make_problem(obs_error=0.0, leader_on_slot=True, n_steps=20, dt=1e-2)
    pb.state0[0, 1:, 6:12] = pb.target0[0]
    out = run_reference(pb)
    assert out["target_obs_error"].max() < 1e-13
    assert out["leader_obs_error"].max() < 1e-13
    assert out["stats"]["sweeps_max"] <= 2


# ------------------------------------------------------------------------------------------------
# (c) Jacobi and coloured Gauss-Seidel: the same trajectories
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "nbrs,pinned",
    [(ring(20), (0, 10)), (random_connected(25, 20, seed=5), (0, 3, 11))],
    ids=["ring20", "random25"],
)
def test_jacobi_and_coloured_give_the_same_trajectories(nbrs, pinned):
    pb = make_problem(nbrs=nbrs, pinned=pinned, gains=1.0, obs_error=10.0, seed=6, dt=1e-2,
                      n_steps=30, record_interval=3)
    a = run_reference(pb, solver="jacobi")
    b = run_reference(pb, solver="coloured")
    for key in ("agents", "u", "s", "target_obs_error", "leader_obs_error", "final_state"):
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-9, err_msg=key)
    sa, sb = a["stats"], b["stats"]
    assert sa["unconverged_steps"] == sb["unconverged_steps"] == 0
    assert sb["sweeps_total"] < sa["sweeps_total"]  # Gauss-Seidel needs fewer sweeps


# ------------------------------------------------------------------------------------------------
# (d) the sliding-mode projection
# ------------------------------------------------------------------------------------------------
def test_sliding_variable_is_projected():
    pb = make_problem(dt=1e-2, obs_error=0.5, seed=8)
    co, solver = make_solver(pb)
    x, target = pb.state0[0].copy(), pb.target0[0].copy()
    h, sigma = pb.dt, co.sigma
    inside = outside = 0
    for _ in range(150):
        x_new, t_new, info = implicit_step(x, target, co, solver, h)
        e = tracking_errors(x_new, t_new, co.leader_offset6, co.cos6, co.sin6)
        s_new = e[:, 4:6] + x_new[:, 18:20]  # (20) at k+1, from the new state
        st = info["s_tilde"]
        small = np.abs(st) <= h * sigma
        np.testing.assert_allclose(s_new[small], 0.0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.abs(s_new[~small]), (np.abs(st) - h * sigma)[~small],
                                   rtol=0, atol=1e-12)
        assert np.all(np.sign(s_new[~small]) == np.sign(st[~small]))
        inside += int(small.sum())
        outside += int((~small).sum())
        x, target = x_new, t_new
    assert inside > 0 and outside > 0  # both branches of the projection were exercised


# ------------------------------------------------------------------------------------------------
# (e) no chattering band
# ------------------------------------------------------------------------------------------------
def test_implicit_observer_has_no_chattering_band_where_explicit_has_one():
    """Paper ring, dt = 1e-3, 3 s: the target observer settles to rounding (implicit) vs the
    explicit band of about 3e-2 (docs/model.md). The leader starts on its slot, so its observer is at
    rest and the implicit solve needs few sweeps (the target observer does not depend on the
    leader); the slow test below runs the paper scenario itself."""
    kw = dict(dt=1e-3, n_steps=3000, record_interval=100, leader_on_slot=True)
    imp = run_reference(make_problem(**kw))
    exp = run_reference(make_problem(scheme="explicit", **kw))
    t = imp["t"]
    late = t >= 1.0
    assert imp["target_obs_error"][0].max() > 0.5  # it starts 0.54 m off
    assert imp["target_obs_error"][-1].max() < 1e-9
    assert imp["target_obs_error"][late].max() < 1e-9
    assert exp["target_obs_error"][late].max(axis=1).min() > 1e-3  # the band, at every record
    assert imp["stats"]["unconverged_steps"] == 0


@pytest.mark.slow
def test_paper_scenario_implicit_has_no_chattering_band():
    pb = make_problem(dt=1e-3, n_steps=3000, record_interval=100)
    out = run_reference(pb)
    late = out["t"] >= 1.0
    assert out["target_obs_error"][late].max() < 1e-9
    assert out["stats"]["unconverged_steps"] == 0


# ------------------------------------------------------------------------------------------------
# (f) sweep statistics
# ------------------------------------------------------------------------------------------------
def test_unconverged_steps_are_counted():
    pb = make_problem(obs_error=5.0, seed=9, dt=1e-2, n_steps=8, implicit_max_sweeps=1)
    st = run_reference(pb)["stats"]
    assert st["sweeps_max"] == 1 and st["sweeps_total"] == 8
    assert 0 < st["unconverged_steps"] <= 8
    assert st["unconverged_max_change"] > pb.implicit_tol
    # with the default budget every step converges, and the statistics say so
    pb = make_problem(obs_error=5.0, seed=9, dt=1e-2, n_steps=8)
    st = run_reference(pb)["stats"]
    assert st["unconverged_steps"] == 0 and st["unconverged_max_change"] == 0.0
    assert 8 <= st["sweeps_total"] <= 8 * st["sweeps_max"] and st["sweeps_max"] > 1


def test_output_layout_and_stats_of_the_implicit_run():
    pb = make_problem(n_steps=7, record_interval=3, obs_error=1.0, seed=1)
    out = run_reference(pb)
    explicit = run_reference(make_problem(n_steps=7, record_interval=3, obs_error=1.0, seed=1,
                                          scheme="explicit"))
    assert set(out) == set(explicit)
    for key in out:
        if key != "stats":
            assert out[key].shape == explicit[key].shape, key
    st = out["stats"]
    assert set(st) == set(explicit["stats"]) | {
        "sweeps_total", "sweeps_max", "unconverged_steps", "unconverged_max_change"}
    assert st["substeps_total"] == 7 and st["substeps_max"] == 1
    assert all(isinstance(st[k], int) for k in st if k not in ("peak_abs_u",
                                                                "unconverged_max_change"))
    assert st["peak_abs_u"] >= np.abs(out["u"]).max()
    np.testing.assert_array_equal(out["agents"][0], pb.state0[0, :, 0:6])
    np.testing.assert_array_equal(out["agents"][-1], out["final_state"][:, 0:6])


def test_unknown_scheme_or_solver_is_refused():
    with pytest.raises(ValueError, match="solver"):
        run_reference(make_problem(), solver="sor")
    with pytest.raises(ValueError, match="scheme"):
        run_reference(make_problem(scheme="rk4"))
    # the explicit scheme ignores the solver keyword
    a = run_reference(make_problem(scheme="explicit", obs_error=1.0), solver="jacobi")
    b = run_reference(make_problem(scheme="explicit", obs_error=1.0))
    np.testing.assert_array_equal(a["final_state"], b["final_state"])


# ------------------------------------------------------------------------------------------------
# One step against a naive loop: serial Gauss-Seidel in follower order (the Taichi kernel's order)
# ------------------------------------------------------------------------------------------------
def naive_implicit_step(pb, X, T):
    """Steps 1-5 one agent and coordinate at a time; the observers by serial Gauss-Seidel."""
    P = pb.params[0].tolist()
    r, h = float(pb.r), float(pb.dt)
    n, m = len(X), len(X) - 1
    indptr, indices, a0 = pb.indptr.tolist(), pb.indices.tolist(), pb.a0.tolist()
    Tn = [T[0] + h * T[2], T[1] + h * T[3], T[2] + h * T[4], T[3] + h * T[5],
          T[4] - h * r * T[4], T[5] - h * r * T[5]]
    Xn = [list(row) for row in X]
    u = [[0.0, 0.0] for _ in range(n)]
    off = pb.leader_offset[0].tolist()

    def errors(row, i):
        if i == 0:
            return [row[c] - T[c] - (off[c] if c < 2 else 0.0) for c in range(6)]
        cs, sn, e = P[i][16], P[i][17], [0.0] * 6
        for lev in range(3):
            px, py = row[6 + 2 * lev], row[7 + 2 * lev]
            dx, dy = row[12 + 2 * lev] - px, row[13 + 2 * lev] - py
            e[2 * lev] = row[2 * lev] - px - (cs * dx - sn * dy)
            e[2 * lev + 1] = row[2 * lev + 1] - py - (sn * dx + cs * dy)
        return e

    def smc(i, ea_new_without_a):  # ea_new_without_a(c, a_nom) -> e_a at k+1
        row = X[i]
        e = errors(row, i)
        k1, k2, k3, sig = P[i][12], P[i][13], P[i][14], P[i][15]
        for c in range(2):
            w = k3 * e[4 + c] + k2 * e[2 + c] + k1 * e[c]
            un = e[4 + c] - w / r
            a_nom = row[4 + c] + h * (-r * row[4 + c] + r * un)
            i_new = row[18 + c] + h * w
            st = ea_new_without_a(c, a_nom) + i_new
            zeta = max(-1.0, min(1.0, st / (h * sig)))
            u[i][c] = un - sig / r * zeta
            Xn[i][c] = row[c] + h * row[2 + c]
            Xn[i][2 + c] = row[2 + c] + h * row[4 + c]
            Xn[i][4 + c] = row[4 + c] + h * (-r * row[4 + c] + r * u[i][c])
            Xn[i][18 + c] = i_new

    smc(0, lambda c, a_nom: a_nom - Tn[4 + c])  # 3. leader
    ref = Tn + Xn[0][0:6]
    # 4. observers: w, warm start, serial Gauss-Seidel sweeps
    W = [[0.0] * 12 for _ in range(m)]
    for q in range(m):
        row = X[q + 1]
        for col in range(12):
            lev = (col % 6) // 2
            if lev < 2:
                drift = row[6 + col + 2]
            else:
                drift = (-r if col < 6 else pb.leader_r_sign * r) * row[6 + col]
            W[q][col] = row[6 + col] + h * drift
    O = [list(v) for v in W]
    for _ in range(pb.implicit_max_sweeps):
        change = 0.0
        for q in range(m):
            nb = indices[indptr[q]:indptr[q + 1]]
            d = len(nb) + a0[q]
            for col in range(12):
                lev = (col % 6) // 2
                g1 = P[q + 1][(0 if col < 6 else 6) + lev] * h
                g2 = P[q + 1][(3 if col < 6 else 9) + lev] * h
                c = sum(O[j][col] for j in nb) + a0[q] * ref[col]
                qq = W[q][col] - c / d
                mm = d * (abs(qq) - g2)
                z = 0.0 if mm <= 0 else math.copysign(
                    2 * mm / (1 + math.sqrt(1 + 4 * d * g1 * mm)), qq)
                new = (z + c) / d
                change = max(change, abs(new - O[q][col]))
                O[q][col] = new
        if change <= pb.implicit_tol:
            break
    for q in range(m):
        Xn[q + 1][6:18] = O[q]
    for i in range(1, n):  # 5. followers, (19) at k+1 with the new observers
        o = O[i - 1]
        cs, sn = P[i][16], P[i][17]

        def ea(c, a_nom, o=o, cs=cs, sn=sn):
            dx, dy = o[10] - o[4], o[11] - o[5]
            rot = cs * dx - sn * dy if c == 0 else sn * dx + cs * dy
            return a_nom - o[4 + c] - rot

        smc(i, ea)
    return np.array(Xn), np.array(Tn), np.array(u)


@pytest.mark.parametrize("method", ["coloured", "jacobi"])
def test_steps_match_a_naive_serial_gauss_seidel_loop(method):
    pb = make_problem(nbrs=random_connected(8, 6, seed=3), pinned=(0, 5), obs_error=5.0, seed=2,
                      dt=1e-2, n_steps=4)
    out = run_reference(pb, solver=method)
    X, T = [list(map(float, row)) for row in pb.state0[0]], list(map(float, pb.target0[0]))
    for k in range(4):
        Xn, Tn, u = naive_implicit_step(pb, X, T)
        np.testing.assert_allclose(out["u"][k], u, rtol=0, atol=1e-9)
        X, T = Xn.tolist(), Tn.tolist()
    np.testing.assert_allclose(out["final_state"], np.array(X), rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["final_target"], np.array(T), rtol=0, atol=1e-15)
