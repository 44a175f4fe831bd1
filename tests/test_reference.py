"""Tests of the NumPy reference backend (ti_encircle.backends.numpy), without the Taichi engine.

The Problem is built by hand (no config / topology modules): the paper's four followers on a ring
1-2-3-4-1 with follower 1 pinned, the section 5 gains, and a short horizon. The reference is
checked against a deliberately naive second implementation of the explicit scheme written here
one follower and one neighbour at a time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ti_encircle.errors import SimulationError
from ti_encircle.problem.build import STATE_COLUMNS, Problem
from ti_encircle.backends.numpy.driver import run_reference
from ti_encircle.backends.numpy.stages import pinning_matrix

R_ACT = 5.6956
RING = [[1, 3], [0, 2], [1, 3], [0, 2]]  # 0-based neighbours of followers 1..4 (ring 1-2-3-4-1)
FOLLOWERS_P0 = [(4.0, 1.0), (-2.0, -4.0), (1.0, 4.5), (-4.5, -1.5)]


def make_problem(
    *,
    dt=1e-3,
    n_steps=10,
    record_interval=1,
    obs_error=0.0,
    seed=0,
    target0=(0.0, 0.0, 0.5, 0.2, 0.0, 0.0),
    substep_limit=0.5,
    max_substeps=100000,
    settle_tol=1e-2,
    leader_r_sign=-1.0,
    nbrs=RING,
    pinned=(0,),
):
    """The paper scenario (docs/model.md) as a hand-built Problem (B = 1)."""
    m = len(nbrs)
    n = m + 1
    indptr = np.zeros(m + 1, dtype=np.int32)
    indptr[1:] = np.cumsum([len(v) for v in nbrs])
    indices = np.array([j for v in nbrs for j in sorted(v)], dtype=np.int32)
    a0 = np.zeros(m)
    a0[list(pinned)] = 1.0
    params = np.zeros((1, n, 18))
    i = np.arange(1, n, dtype=np.float64)
    params[0, 1:, 0:3] = i[:, None]  # alpha = i
    params[0, 1:, 3:6] = i[:, None]  # beta = i
    params[0, 1:, 6:9] = 0.5 * i[:, None]  # gamma = 0.5 i
    params[0, 1:, 9:12] = 0.5 * i[:, None]  # kappa = 0.5 i
    params[0, :, 12:16] = (2.0, 3.0, 5.0, 1.0)  # k1, k2, k3, sigma
    ang = 2 * math.pi * np.arange(n) / n
    params[0, :, 16] = np.cos(ang)
    params[0, :, 17] = np.sin(ang)
    l, theta0 = 2.0, math.pi / 5
    target = np.array(target0, dtype=np.float64)
    state0 = np.zeros((1, n, 20))
    state0[0, 0, 0:2] = (-3.0, 2.0)
    state0[0, 1:, 0:2] = FOLLOWERS_P0[:m]
    if obs_error:  # truth plus up to obs_error (m) per level 2-vector
        rng = np.random.default_rng(seed)
        scale = obs_error / math.sqrt(2)
        state0[0, 1:, 6:12] = target + scale * rng.uniform(-1, 1, size=(m, 6))
        state0[0, 1:, 12:18] = state0[0, 0, 0:6] + scale * rng.uniform(-1, 1, size=(m, 6))
    rec = np.arange(0, n_steps + 1, record_interval, dtype=np.int64)
    if rec[-1] != n_steps:
        rec = np.append(rec, n_steps)
    deg = np.diff(indptr)
    return Problem(
        n_followers=m,
        batch=1,
        r=R_ACT,
        dt=dt,
        n_steps=n_steps,
        record_steps=rec,
        leader_r_sign=leader_r_sign,
        substep_limit=substep_limit,
        max_substeps=max_substeps,
        settle_tol=settle_tol,
        indptr=indptr,
        indices=indices,
        a0=a0,
        row_abs_sum_max=float(np.max(2 * deg + a0)),
        params=params,
        leader_offset=np.array([[l * math.cos(theta0), l * math.sin(theta0)]]),
        state0=state0,
        target0=target[None, :].copy(),
        l=l,
        theta0=theta0,
    )


# ------------------------------------------------------------------------------------------------
# A second, naive implementation of the explicit scheme: one agent, neighbour, coordinate at a time
# ------------------------------------------------------------------------------------------------
def _sign(v):
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def naive_eval(pb, X, T):
    """f(X, T) as plain Python loops. Returns (dX, dT, u, s, rho)."""
    n = len(X)
    P = pb.params[0].tolist()
    a0 = pb.a0.tolist()
    indptr, indices = pb.indptr.tolist(), pb.indices.tolist()
    r = float(pb.r)
    dX = [[0.0] * 20 for _ in range(n)]
    u = [[0.0, 0.0] for _ in range(n)]
    s = [[0.0, 0.0] for _ in range(n)]
    rho_max = 0.0
    ref_t = list(T)
    ref_l = list(X[0][0:6])
    for q in range(n - 1):  # follower m = q + 1
        row = X[q + 1]
        nbrs = indices[indptr[q] : indptr[q + 1]]
        for obs, base, ref, gbase in (("phi", 6, ref_t, 0), ("psi", 12, ref_l, 6)):
            for lev in range(3):
                for c in range(2):
                    col = base + 2 * lev + c
                    zz = 0.0
                    for j in nbrs:
                        zz += row[col] - X[j + 1][col]
                    zz += a0[q] * (row[col] - ref[2 * lev + c])
                    a = P[q + 1][gbase + lev]  # alpha or gamma
                    b = P[q + 1][gbase + 3 + lev]  # beta or kappa
                    rho_max = max(rho_max, 2 * a * abs(zz))
                    if lev < 2:
                        drift = row[col + 2]
                    elif obs == "phi":
                        drift = -r * row[col]
                    else:
                        drift = pb.leader_r_sign * r * row[col]
                    dX[q + 1][col] = drift - a * abs(zz) ** 2 * _sign(zz) - b * _sign(zz)
    for i in range(n):
        row = X[i]
        e = [0.0] * 6
        if i == 0:  # (18)
            off = pb.leader_offset[0].tolist()
            for c in range(6):
                e[c] = row[c] - T[c] - (off[c] if c < 2 else 0.0)
        else:  # (19)
            cs, sn = P[i][16], P[i][17]
            for lev in range(3):
                phx, phy = row[6 + 2 * lev], row[7 + 2 * lev]
                dx, dy = row[12 + 2 * lev] - phx, row[13 + 2 * lev] - phy
                e[2 * lev] = row[2 * lev] - phx - (cs * dx - sn * dy)
                e[2 * lev + 1] = row[2 * lev + 1] - phy - (sn * dx + cs * dy)
        k1, k2, k3, sig = P[i][12], P[i][13], P[i][14], P[i][15]
        for c in range(2):
            w = k3 * e[4 + c] + k2 * e[2 + c] + k1 * e[c]
            s[i][c] = e[4 + c] + row[18 + c]
            u[i][c] = e[4 + c] - w / r - sig / r * _sign(s[i][c])
            dX[i][c] = row[2 + c]
            dX[i][2 + c] = row[4 + c]
            dX[i][4 + c] = -r * row[4 + c] + r * u[i][c]
            dX[i][18 + c] = w
    dT = [T[2], T[3], T[4], T[5], -r * T[4], -r * T[5]]
    return dX, dT, u, s, pb.row_abs_sum_max * rho_max


def naive_run(pb, n_steps):
    """n_steps outer steps of the scheme; returns (X, T, list of n_k, u0, s0, peak |u|)."""
    X = [list(map(float, row)) for row in pb.state0[0]]
    T = list(map(float, pb.target0[0]))
    nks = []
    u0 = s0 = None
    peak = 0.0
    for k in range(n_steps):
        _, _, u, s, rho = naive_eval(pb, X, T)
        if k == 0:
            u0, s0 = u, s
        nk = max(1, math.ceil(pb.dt * rho / pb.substep_limit))
        nks.append(nk)
        h = pb.dt / nk
        for _ in range(nk):
            dX, dT, u, _, _ = naive_eval(pb, X, T)
            peak = max(peak, max(abs(v) for row in u for v in row))
            X = [[X[i][c] + h * dX[i][c] for c in range(20)] for i in range(len(X))]
            T = [T[c] + h * dT[c] for c in range(6)]
    u = naive_eval(pb, X, T)[2]  # the final state is evaluated too
    peak = max(peak, max(abs(v) for row in u for v in row))
    return np.array(X), np.array(T), nks, np.array(u0), np.array(s0), peak


# ------------------------------------------------------------------------------------------------
def test_pinning_matrix():
    pb = make_problem()
    h = pinning_matrix(pb.indptr, pb.indices, pb.a0).toarray()
    expect = np.array(
        [[3, -1, 0, -1], [-1, 2, -1, 0], [0, -1, 2, -1], [-1, 0, -1, 2]], dtype=float
    )
    np.testing.assert_array_equal(h, expect)


@pytest.mark.parametrize("obs_error", [0.0, 1.0])
def test_one_step_matches_naive_loop(obs_error):
    pb = make_problem(n_steps=1, obs_error=obs_error, seed=3)
    out = run_reference(pb)
    X, T, nks, u0, s0, _ = naive_run(pb, 1)
    np.testing.assert_allclose(out["final_state"], X, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out["final_target"], T, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(out["u"][0], u0, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(out["s"][0], s0, rtol=1e-13, atol=1e-13)
    assert out["stats"]["substeps_total"] == sum(nks)
    if obs_error:  # the state really moved in every observer column
        assert np.all(out["final_state"][1:, 6:18] != pb.state0[0, 1:, 6:18])


def test_steps_with_substeps_match_naive_loop():
    """Large observer errors: several sub-steps per step, still the same as the naive loop."""
    pb = make_problem(n_steps=4, obs_error=30.0, seed=5)
    out = run_reference(pb)
    X, T, nks, _, _, _ = naive_run(pb, 4)
    assert max(nks) > 1
    assert out["stats"]["substeps_max"] == max(nks)
    assert out["stats"]["substeps_total"] == sum(nks)
    np.testing.assert_allclose(out["final_state"], X, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(out["final_target"], T, rtol=1e-14, atol=1e-15)


def test_printed_plus_r_switch_matches_naive_loop():
    pb = make_problem(n_steps=2, obs_error=1.0, seed=7, leader_r_sign=1.0)
    out = run_reference(pb)
    X, _, _, _, _, _ = naive_run(pb, 2)
    np.testing.assert_allclose(out["final_state"], X, rtol=1e-13, atol=1e-13)


def test_output_shapes_and_keys():
    pb = make_problem(n_steps=7, record_interval=3)
    out = run_reference(pb)
    assert set(out) == {
        "t", "target", "agents", "u", "s", "target_obs_error", "leader_obs_error",
        "final_state", "final_target", "stats",
    }
    R, N, M = 4, 5, 4
    assert out["t"].shape == (R,)
    assert out["target"].shape == (R, 6)
    assert out["agents"].shape == (R, N, 6)
    assert out["u"].shape == out["s"].shape == (R, N, 2)
    assert out["target_obs_error"].shape == out["leader_obs_error"].shape == (R, M)
    assert out["final_state"].shape == (N, 20)
    assert out["final_target"].shape == (6,)
    st = out["stats"]
    assert set(st) == {"last_exceed_target", "last_exceed_leader", "peak_abs_u",
                       "substeps_total", "substeps_max"}
    assert all(isinstance(st[k], int) for k in st if k != "peak_abs_u")
    assert isinstance(st["peak_abs_u"], float)
    assert st["substeps_total"] == 7 and st["substeps_max"] == 1  # zero-error start: no sub-steps


# ------------------------------------------------------------------------------------------------
# (b) the sub-step rule
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("obs_error", [100.0, 300.0])
def test_substeps_keep_large_observer_errors_stable(obs_error):
    pb = make_problem(n_steps=200, record_interval=50, obs_error=obs_error, seed=1)
    out = run_reference(pb)
    st = out["stats"]
    assert st["substeps_max"] > 1
    assert st["substeps_total"] > pb.n_steps
    assert np.all(np.isfinite(out["final_state"]))
    # the observers are contracting, not exploding
    assert out["target_obs_error"][-1].max() < out["target_obs_error"][0].max()
    assert out["leader_obs_error"][-1].max() < out["leader_obs_error"][0].max()


def test_without_substeps_the_state_blows_up_with_a_named_quantity():
    # substep_limit = 1e300 disables the rule (n_k = 1) up to overflow. (With 1e12 the rule still
    # catches the explosion, as "n_k > max_substeps", once rho passes ~1e20.)
    pb = make_problem(n_steps=200, obs_error=300.0, seed=1, substep_limit=1e300)
    with pytest.raises(SimulationError) as exc:
        run_reference(pb)
    msg = str(exc.value)
    step = int(msg.split("outer step ")[1].split(",")[0])
    assert step < 20  # within milliseconds at dt = 1e-3 (docs/model.md)
    assert "non-finite" in msg
    assert "t = " in msg and "sub-step 1 of 1" in msg
    assert "follower " in msg
    assert any(name in msg for name in STATE_COLUMNS[6:18])  # an observer quantity
    assert "smaller dt" in msg


def test_max_substeps_exceeded_names_rho_and_remedies():
    pb = make_problem(n_steps=5, obs_error=100.0, seed=1, max_substeps=2)
    with pytest.raises(SimulationError) as exc:
        run_reference(pb)
    msg = str(exc.value)
    assert "outer step 0" in msg and "t = 0 s" in msg
    assert "rho = " in msg and "max_substeps = 2" in msg
    assert "smaller dt" in msg and "larger integration.max_substeps" in msg
    # the required number is the rule's own
    X = [list(r) for r in pb.state0[0]]
    rho = naive_eval(pb, X, list(pb.target0[0]))[4]
    need = math.ceil(pb.dt * rho / pb.substep_limit)
    assert f"{need} sub-steps needed" in msg


def test_non_finite_initial_state_is_reported():
    pb = make_problem(n_steps=3)
    pb.state0[0, 2, 9] = np.nan
    with pytest.raises(SimulationError, match=r"follower 2, target-observer phi_v\[y\]"):
        run_reference(pb)


# ------------------------------------------------------------------------------------------------
# (c) recording
# ------------------------------------------------------------------------------------------------
def test_record_steps_with_final_step_off_the_interval():
    pb = make_problem(n_steps=25, record_interval=10, obs_error=1.0, seed=2)
    np.testing.assert_array_equal(pb.record_steps, [0, 10, 20, 25])
    out = run_reference(pb)
    np.testing.assert_allclose(out["t"], [0.0, 0.010, 0.020, 0.025], rtol=0, atol=1e-15)
    # first record is the initial state, last the final state
    np.testing.assert_array_equal(out["agents"][0], pb.state0[0, :, 0:6])
    np.testing.assert_array_equal(out["target"][0], pb.target0[0])
    np.testing.assert_array_equal(out["agents"][-1], out["final_state"][:, 0:6])
    np.testing.assert_array_equal(out["target"][-1], out["final_target"])

    # dense recording of the same run holds the same rows at the same steps
    dense = run_reference(make_problem(n_steps=25, record_interval=1, obs_error=1.0, seed=2))
    assert dense["t"].shape == (26,)
    for key in ("target", "agents", "u", "s", "target_obs_error", "leader_obs_error"):
        np.testing.assert_array_equal(out[key], dense[key][[0, 10, 20, 25]], err_msg=key)
    np.testing.assert_array_equal(out["final_state"], dense["final_state"])
    assert out["stats"] == dense["stats"]

    # a shorter run stops on the same state (recording does not perturb the run)
    short = run_reference(make_problem(n_steps=20, record_interval=10, obs_error=1.0, seed=2))
    np.testing.assert_array_equal(short["agents"], out["agents"][:3])
    np.testing.assert_array_equal(short["final_state"][:, 0:6], out["agents"][2])


def test_recorded_u_s_and_errors_are_evaluated_at_the_recorded_state():
    pb = make_problem(n_steps=3, record_interval=1, obs_error=2.0, seed=4)
    out = run_reference(pb)
    X, T, _, u0, s0, _ = naive_run(pb, 3)
    _, _, u3, s3, _ = naive_eval(pb, [list(r) for r in X], list(T))
    np.testing.assert_allclose(out["u"][-1], u3, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out["s"][-1], s3, rtol=1e-12, atol=1e-12)
    # observer errors: max over levels of the 2-norm
    for name, cols, ref in (
        ("target_obs_error", slice(6, 12), T),
        ("leader_obs_error", slice(12, 18), X[0, 0:6]),
    ):
        d = (X[1:, cols] - ref).reshape(4, 3, 2)
        np.testing.assert_allclose(out[name][-1], np.linalg.norm(d, axis=2).max(axis=1), rtol=1e-12)


def test_progress_callback():
    calls = []
    run_reference(make_problem(n_steps=12000, dt=1e-4, record_interval=1000), progress=calls.append)
    assert calls[0] == 5000 and calls[-1] == 12000
    assert calls == sorted(calls)


# ------------------------------------------------------------------------------------------------
# (d) settling statistics
# ------------------------------------------------------------------------------------------------
def test_last_exceed_is_minus_one_when_never_above():
    # static target at the origin and zero observer states: the target observer is exact forever
    pb = make_problem(n_steps=50, target0=(0, 0, 0, 0, 0, 0), settle_tol=1e-12)
    out = run_reference(pb)
    assert np.all(out["target_obs_error"] == 0.0)
    assert out["stats"]["last_exceed_target"] == -1
    # the leader observer starts 3.6 m off and cannot settle in 50 ms: above at the final step
    assert out["stats"]["last_exceed_leader"] == pb.n_steps


def test_last_exceed_is_the_last_step_above_tolerance():
    base = make_problem(n_steps=400, record_interval=1, obs_error=1.0, seed=6)
    series = run_reference(base)
    terr = series["target_obs_error"].max(axis=1)
    lerr = series["leader_obs_error"].max(axis=1)
    for tol in (terr[100], terr[300], 0.5 * terr.min(), 2 * terr.max()):
        pb = make_problem(n_steps=400, record_interval=97, obs_error=1.0, seed=6, settle_tol=tol)
        st = run_reference(pb)["stats"]  # sparse recording: the stats still see every step
        above = np.flatnonzero(terr > tol)
        assert st["last_exceed_target"] == (int(above[-1]) if above.size else -1)
        above = np.flatnonzero(lerr > tol)
        assert st["last_exceed_leader"] == (int(above[-1]) if above.size else -1)


def test_peak_abs_u_covers_every_evaluation():
    pb = make_problem(n_steps=3, record_interval=3, obs_error=30.0, seed=8)
    out = run_reference(pb)
    _, _, nks, _, _, peak = naive_run(pb, 3)
    assert out["stats"]["substeps_max"] == max(nks) > 1
    # the recorded evaluations are a subset of all evaluations
    assert out["stats"]["peak_abs_u"] >= np.abs(out["u"]).max()
    assert out["stats"]["peak_abs_u"] == pytest.approx(peak, rel=1e-12)


def test_batch_other_than_one_is_refused():
    pb = make_problem()
    pb.batch = 2
    with pytest.raises(ValueError, match="batch"):
        run_reference(pb)


@pytest.mark.slow
def test_paper_scenario_settling_matches_notes():
    """The paper scenario at dt = 1e-4 over 30 s (about 20 s in NumPy): the behaviour docs/model.md describes."""
    pb = make_problem(dt=1e-4, n_steps=300_000, record_interval=1000)
    out = run_reference(pb)
    st = out["stats"]
    t_target = (st["last_exceed_target"] + 1) * pb.dt
    t_leader = (st["last_exceed_leader"] + 1) * pb.dt
    assert 0.2 < t_target < 1.0  # "the target observer settles in about half a second"
    assert 9.0 < t_leader < 13.0  # "converges only once the leader has nearly settled, ~11 s in"
    assert st["substeps_max"] == 1
    dist = np.linalg.norm(out["agents"][-1, :, 0:2] - out["target"][-1, 0:2], axis=1)
    np.testing.assert_allclose(dist, 2.0, atol=0.05)
    ang = np.arctan2(*(out["agents"][-1, :, 0:2] - out["target"][-1, 0:2]).T[::-1])
    slots = math.pi / 5 + 2 * math.pi * np.arange(5) / 5
    np.testing.assert_allclose(np.angle(np.exp(1j * (ang - slots))), 0.0, atol=0.02)
