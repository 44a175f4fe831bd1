"""Per-link rules of imperfect communication: loss rates, Gilbert-Elliott, hold, delay ring,
dropout schedules and the graph checks after removal.

Every random quantity comes from fixed seeds (the tests are deterministic); measured rates are
tested against their closed forms at 99.9 % two-sided confidence (z = 3.29) of the sampling error.
"""

import functools

import numpy as np
import pytest

import types

from ti_encircle.features.communication import numpy as _np_comm
from ti_encircle.features.communication import taichi as _ti_comm
from ti_encircle.features.communication import taichi_loss as _ti_loss
from ti_encircle.features.communication import links as _links

#: The link rules of the three modules under one name.
cl = types.SimpleNamespace(**{**vars(_links), **vars(_np_comm), **vars(_ti_comm),
                              **vars(_ti_loss)})
from ti_encircle.topology import topology_from_edges

Z = 3.29  # 99.9 % two-sided
LINKS, STEPS = 400, 2500


def _grid():
    """(receiver, sender, step) of LINKS directed links over STEPS steps, shape (STEPS, LINKS)."""
    recv = np.arange(1, LINKS + 1)
    send = (recv % LINKS) + 1
    return recv[None, :], send[None, :], np.arange(STEPS)[:, None]


@pytest.mark.parametrize("p", [0.05, 0.2, 0.5])
def test_bernoulli_loss_rate_matches_p(p):
    recv, send, step = _grid()
    lost = cl.bernoulli_lost(17, 0, step, recv, send, p)
    n = lost.size
    assert abs(lost.mean() - p) < Z * np.sqrt(p * (1 - p) / n)
    # independent in time: the rate after a loss is still p
    after = lost[1:][lost[:-1]]
    assert abs(after.mean() - p) < Z * np.sqrt(p * (1 - p) / after.size)


def test_bernoulli_loss_extremes_and_streams():
    recv, send, step = _grid()
    assert not cl.bernoulli_lost(1, 0, step, recv, send, 0.0).any()
    assert cl.bernoulli_lost(1, 0, step, recv, send, 1.0).all()
    a = cl.bernoulli_lost(1, 0, step, recv, send, 0.3)
    assert np.array_equal(a, cl.bernoulli_lost(1, 0, step, recv, send, 0.3))
    b = cl.bernoulli_lost(1, 1, step, recv, send, 0.3)  # another member
    assert 0.3 < np.mean(a != b) < 0.5  # 2 p (1 - p) = 0.42 for independent streams


def test_ge_stationary_law_in_closed_form():
    p_gb, p_bg, lg, lb = 0.03, 0.2, 0.01, 0.7
    t = np.array([[1 - p_gb, p_gb], [p_bg, 1 - p_bg]])
    pi = np.linalg.matrix_power(t, 2000)[0]
    assert cl.ge_stationary_bad(p_gb, p_bg) == pytest.approx(pi[1], rel=1e-12)
    assert cl.ge_stationary_loss(p_gb, p_bg, lg, lb) == pytest.approx(pi @ [lg, lb], rel=1e-12)
    # the asymptotic variance against the exact one of a long mean (sum of the covariances)
    r = pi @ [lg, lb]
    lam = 1 - p_gb - p_bg
    covs = [(lb - lg) ** 2 * pi[0] * pi[1] * lam**k for k in range(1, 4000)]
    assert cl.ge_rate_variance(p_gb, p_bg, lg, lb) == pytest.approx(r * (1 - r) + 2 * sum(covs),
                                                                   rel=1e-9)
    with pytest.raises(ValueError, match="p_gb \\+ p_bg"):
        cl.ge_stationary_bad(0.0, 0.0)


@functools.lru_cache(maxsize=4)
def _run_ge(p_gb, p_bg, lg, lb, seed=5, member=0):
    """(lost, bad) of LINKS links over STEPS steps (cached: tests share the runs; read only)."""
    recv, send, _ = _grid()
    state = cl.ge_initial_state(seed, member, recv[0], send[0], p_gb, p_bg)
    lost = np.zeros((STEPS, LINKS), bool)
    bad = np.zeros((STEPS, LINKS), bool)
    for k in range(STEPS):
        bad[k] = state == cl.BAD
        lost[k], state = cl.ge_step(state, seed, member, k, recv[0], send[0], p_gb, p_bg, lg, lb)
    return lost, bad


@pytest.mark.parametrize("params", [(0.05, 0.25, 0.0, 1.0), (0.01, 0.1, 0.02, 0.6)])
def test_gilbert_elliott_loss_rate_matches_the_stationary_rate(params):
    lost, bad = _run_ge(*params)
    n = lost.size
    r = cl.ge_stationary_loss(*params)
    # correlated in time: the sampling error uses the chain's asymptotic variance
    assert abs(lost.mean() - r) < Z * np.sqrt(cl.ge_rate_variance(*params) / n)
    pb = cl.ge_stationary_bad(*params[:2])
    lam = 1 - params[0] - params[1]
    var_bad = pb * (1 - pb) * (1 + lam) / (1 - lam)
    assert abs(bad.mean() - pb) < Z * np.sqrt(var_bad / n)
    # started stationary: the first step's bad fraction is pi_bad already
    assert abs(bad[0].mean() - pb) < Z * np.sqrt(pb * (1 - pb) / LINKS)
    # losses come in bursts: a loss is followed by a loss more often than the mean rate
    assert lost[1:][lost[:-1]].mean() > r + 0.1


def test_gilbert_elliott_bad_spells_last_one_over_p_bg():
    p_gb, p_bg = 0.05, 0.25
    _, bad = _run_ge(p_gb, p_bg, 0.0, 1.0)
    # ends of bad spells: bad at k, good at k+1; mean length = (bad steps) / (exits)
    exits = (bad[:-1] & ~bad[1:]).sum()
    mean_len = bad[:-1].sum() / exits
    # geometric spell lengths, mean 1/p_bg = 4, sd sqrt(1-p_bg)/p_bg = 3.46
    assert abs(mean_len - 1 / p_bg) < Z * np.sqrt(1 - p_bg) / p_bg / np.sqrt(exits) * 1.5


def test_taichi_loss_rules_match_numpy():
    import taichi as ti

    from ti_encircle.backends.taichi.engine import ensure_taichi

    ensure_taichi("cpu")

    @ti.kernel
    def run(recv: ti.types.ndarray(dtype=ti.i64, ndim=1), send: ti.types.ndarray(dtype=ti.i64, ndim=1),
            state: ti.types.ndarray(dtype=ti.i32, ndim=1), bern: ti.types.ndarray(dtype=ti.i32, ndim=2),
            ge: ti.types.ndarray(dtype=ti.i32, ndim=2), steps: ti.i32):
        for e in range(recv.shape[0]):
            s = state[e]
            for k in range(steps):
                bern[k, e] = ti.select(cl.func_bernoulli_lost(3, 1, k, recv[e], send[e], 0.3), 1, 0)
                lost = cl.func_ge_lost(3, 1, k, recv[e], send[e], ti.select(s == 1, 0.8, 0.02))
                s = cl.func_ge_next(s, 3, 1, k, recv[e], send[e], 0.05, 0.25)
                ge[k, e] = ti.select(lost, 1, 0)
            state[e] = s

    recv, send, _ = _grid()
    recv, send, steps = recv[0].astype(np.int64), send[0].astype(np.int64), 300
    s0 = cl.ge_initial_state(3, 1, recv, send, 0.05, 0.25)
    state = s0.astype(np.int32)
    bern = np.zeros((steps, LINKS), np.int32)
    ge = np.zeros((steps, LINKS), np.int32)
    run(recv, send, state, bern, ge, steps)
    assert np.array_equal(bern.astype(bool),
                          cl.bernoulli_lost(3, 1, np.arange(steps)[:, None], recv, send, 0.3))
    s = s0
    for k in range(steps):
        lost, s = cl.ge_step(s, 3, 1, k, recv, send, 0.05, 0.25, 0.02, 0.8)
        assert np.array_equal(ge[k].astype(bool), lost), k
    assert np.array_equal(state, s)


def test_hold_keeps_the_last_received_value():
    held = np.zeros((1, 3, 12))
    for k, lost in enumerate([[False, True, False], [True, True, False], [False, True, True]]):
        fresh = np.full((1, 3, 12), k + 1.0)
        used = cl.hold(fresh, held, np.array([lost]))
    assert used[0, :, 0].tolist() == [3.0, 0.0, 2.0]


def test_link_slots_and_carrying_state_across_a_rebuild():
    # path 1-2-3 pinned at 1: CSR rows 1: [2], 2: [1, 3], 3: [2]
    recv, send = cl.link_endpoints([0, 1, 3, 4], [1, 0, 2, 1])
    assert list(zip(recv.tolist(), send.tolist())) == [(1, 2), (2, 1), (2, 3), (3, 2),
                                                       (1, 0), (2, 0), (3, 0)]
    vals = np.arange(7, dtype=float)[None, :, None] * np.ones((2, 1, 12))
    # the new graph: 1-3 and 2-3 (2-1 lost, 1-3 new)
    nr, ns = cl.link_endpoints([0, 1, 2, 4], [2, 2, 0, 1])
    out = cl.carry_link_state(recv, send, nr, ns, vals, -1.0)
    assert out[0, :, 0].tolist() == [-1.0, 2.0, -1.0, 3.0, 4.0, 5.0, 6.0]
    assert out.shape == (2, 7, 12)


def test_broadcast_columns():
    state = np.arange(2 * 3 * 20, dtype=float).reshape(2, 3, 20)
    target = -np.arange(12, dtype=float).reshape(2, 6)
    b = cl.broadcast(state, target)
    assert b.shape == (2, 3, 12) and len(cl.BROADCAST_COLUMNS) == 12
    assert np.array_equal(b[:, 1:], state[:, 1:, 6:18])
    assert np.array_equal(b[:, 0, :6], target) and np.array_equal(b[:, 0, 6:], state[:, 0, :6])


# ----------------------------------------------------------------------------- delay
def test_delay_is_a_whole_number_of_steps():
    assert cl.delay_steps(0.003, 1e-3) == 3
    assert cl.delay_steps(0.0, 1e-3) == 0
    with pytest.raises(ValueError, match="whole number of steps"):
        cl.delay_steps(0.0025, 1e-3)


@pytest.mark.parametrize("scheme, d", [("explicit", 1), ("explicit", 4), ("implicit", 3)])
def test_ring_reads_the_broadcast_lag_steps_old(scheme, d):
    lag = cl.ring_lag(d, scheme)
    depth = cl.ring_depth(lag)
    assert depth == lag + 1
    hist = [np.full((2, 5, 12), float(k)) for k in range(20)]  # broadcast of step k is k
    ring = cl.ring_init(hist[0], depth)
    for k in range(20):
        w, r = cl.ring_write_slot(k, depth), cl.ring_read_slot(k, depth)
        assert w != r  # reads and writes of one step never share a slot: no race
        ring[:, w] = hist[k]
        got = ring[:, r]
        assert np.all(got == max(k - lag, 0)), (k, got[0, 0, 0])


def test_ring_lag_per_scheme():
    assert cl.ring_lag(0, "explicit") == 0 and cl.ring_depth(0) == 0
    assert cl.ring_lag(1, "implicit") == 0  # reads src: the state at k = (k + 1) - 1
    assert cl.ring_lag(5, "implicit") == 4 and cl.ring_lag(5, "explicit") == 5
    with pytest.raises(ValueError, match="scheme"):
        cl.ring_lag(1, "rk4")


def test_taichi_ring_slots_match():
    import taichi as ti

    from ti_encircle.backends.taichi.engine import ensure_taichi

    ensure_taichi("cpu")

    @ti.kernel
    def slots(out: ti.types.ndarray(dtype=ti.i64, ndim=2), depth: ti.i64):
        for k in range(out.shape[0]):
            out[k, 0] = cl.func_ring_write_slot(ti.cast(k, ti.i64), depth)
            out[k, 1] = cl.func_ring_read_slot(ti.cast(k, ti.i64), depth)

    out = np.zeros((50, 2), np.int64)
    slots(out, 4)
    assert out.tolist() == [[cl.ring_write_slot(k, 4), cl.ring_read_slot(k, 4)] for k in range(50)]


# ----------------------------------------------------------------------------- dropout
def test_explicit_dropout_schedule():
    ev = cl.dropout_schedule([{"follower": 3, "t": 2.0}, (1, 0.5), {"follower": 2, "t": 2.0}], 4)
    assert [(e.follower, e.t) for e in ev] == [(1, 0.5), (2, 2.0), (3, 2.0)]
    with pytest.raises(ValueError, match=r"\[0\].follower: follower 5 does not exist"):
        cl.dropout_schedule([(5, 1.0)], 4)
    with pytest.raises(ValueError, match="twice"):
        cl.dropout_schedule([(2, 1.0), (2, 3.0)], 4)
    with pytest.raises(ValueError, match=r"\[0\].t"):
        cl.dropout_schedule([(2, -1.0)], 4)
    assert cl.dropout_step(0.5, 1e-3) == 500 and cl.dropout_step(0.5004, 1e-3) == 501
    assert cl.dropout_step(0.0, 1e-3) == 0


def test_random_dropout_count_matches_the_exponential_law():
    m, rate, t_final = 20_000, 0.05, 4.0
    ev = cl.random_dropout(rate, 11, m, t_final)
    q = 1 - np.exp(-rate * t_final)
    assert abs(len(ev) - m * q) < Z * np.sqrt(m * q * (1 - q))
    t = np.array([e.t for e in ev])
    assert np.all(np.diff(t) >= 0) and t.max() <= t_final
    # conditional on failing by t_final the times follow the truncated exponential: mean check
    mean = 1 / rate - t_final * np.exp(-rate * t_final) / q
    sd = np.sqrt(np.mean((t - mean) ** 2))
    assert abs(t.mean() - mean) < Z * sd / np.sqrt(len(t))
    assert ev == cl.random_dropout(rate, 11, m, t_final)  # reproducible
    other = cl.random_dropout(rate, 12, m, t_final)
    assert {e.follower for e in other} != {e.follower for e in ev}
    assert cl.random_dropout(0.0, 1, 10, 5.0) == []


def _lam_topology(m, edges, pinned):
    return topology_from_edges(m, np.asarray(edges), pinned).lambda_min_h


def test_graph_check_after_removal_on_a_path():
    edges = [(1, 2), (2, 3), (3, 4), (4, 5)]
    full = cl.check_graph(5, edges, [1])
    assert full.connected and full.assumption_2_1 and not full.cut_off
    assert full.lambda_min_h == pytest.approx(_lam_topology(5, edges, [1]), rel=1e-9)
    g = cl.check_graph(5, edges, [1], dropped=[3])
    assert not g.connected and g.components == [[1, 2], [4, 5]] and g.cut_off == [4, 5]
    assert g.lambda_min_h == 0.0 and not g.assumption_2_1
    # pinned on both sides: disconnected, but every component still reaches the leader
    g2 = cl.check_graph(5, edges, [1, 5], dropped=[3])
    assert not g2.connected and g2.cut_off == [] and g2.lambda_min_h > 0
    assert g2.lambda_min_h == pytest.approx(_lam_topology(2, [(1, 2)], [1]), rel=1e-9)


def test_graph_check_on_a_ring_and_losing_the_pinned_follower():
    ring = [(i, i % 6 + 1) for i in range(1, 7)]
    g = cl.check_graph(6, ring, [1], dropped=[4])
    assert g.connected and g.assumption_2_1 and g.remaining == [1, 2, 3, 5, 6]
    path = [(1, 2), (2, 3), (3, 4), (4, 5)]  # 5-6-1-2-3 relabelled: 1 in the middle
    assert g.lambda_min_h == pytest.approx(_lam_topology(5, path, [3]), rel=1e-9)
    g = cl.check_graph(6, ring, [1], dropped=[1])
    assert g.connected and g.cut_off == [2, 3, 4, 5, 6] and not g.assumption_2_1
    assert cl.check_graph(3, [(1, 2)], [1], dropped=[1, 2, 3]).remaining == []


def test_graph_check_sparse_eigenvalue_branch():
    m = 60
    edges = [(i, i + 1) for i in range(1, m)]
    dense = cl.check_graph(m, edges, [1, m], dropped=[30])
    sparse = cl.check_graph(m, edges, [1, m], dropped=[30], eig_limit=10)
    assert sparse.lambda_min_h == pytest.approx(dense.lambda_min_h, rel=1e-8)


# ----------------------------------------------------------------------------- switching
def test_proximity_edges_match_brute_force():
    pos = np.random.default_rng(4).uniform(0, 10, size=(80, 2))
    r = 1.7
    got = cl.proximity_edges(pos, r)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
    i, j = np.nonzero(np.triu(d < r, k=1))
    assert got.tolist() == np.stack([i + 1, j + 1], axis=1).tolist()
    # exactly R_c apart: not linked
    assert cl.proximity_edges(np.array([[0.0, 0.0], [2.0, 0.0]]), 2.0).shape == (0, 2)


def test_schedule_index_cycles_with_the_dwell():
    idx = [cl.schedule_index(k, 1e-3, 0.25, 3) for k in range(0, 1001, 125)]
    assert idx == [0, 0, 1, 1, 2, 2, 0, 0, 1]


def test_deliver_one_step_noise_loss_and_hold():
    from ti_encircle.core.streams import link_noise

    recv, send = cl.link_endpoints([0, 1, 3, 4], [1, 0, 2, 1])  # path 1-2-3 plus leader slots
    e = len(recv)
    sent0 = np.random.default_rng(0).normal(size=(3, 4, 12))
    held = np.zeros((3, e, 12))
    vals, lost = cl.deliver(sent0, recv, send, 0, held)  # perfect: the senders' values
    assert np.array_equal(vals, sent0[:, send]) and not lost.any() and vals is held
    std = [0.1, 0.01, 0.001]
    sent1 = sent0 + 1.0
    vals, lost = cl.deliver(sent1, recv, send, 1, held, members=[4, 5, 6], noise_std=std,
                            noise_seed=9, loss=0.5, loss_seed=2)
    assert lost.any() and not lost.all()
    noisy = sent1[:, send] + link_noise(9, np.array([4, 5, 6])[:, None], 1, recv[None],
                                        send[None], std)
    assert np.array_equal(vals[~lost], noisy[~lost])  # delivered: sent + this step's noise
    assert np.array_equal(vals[lost], sent0[:, send][lost])  # lost: the value held from step 0
    assert np.array_equal(lost, cl.bernoulli_lost(2, np.array([4, 5, 6])[:, None], 1, recv[None],
                                                  send[None], 0.5))
    ge = np.ones((3, e), np.int8)  # all bad, loss_bad = 1: everything lost this step
    before = held.copy()
    vals, lost = cl.deliver(sent1, recv, send, 2, held, loss=(0.1, 0.5, 0.0, 1.0), ge_state=ge)
    assert lost.all() and np.array_equal(vals, before) and 0 < (ge == cl.GOOD).sum() < ge.size
    with pytest.raises(ValueError, match="ge_state"):
        cl.deliver(sent1, recv, send, 2, held, loss=(0.1, 0.5, 0.0, 1.0))
