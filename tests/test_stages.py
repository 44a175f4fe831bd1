"""Each paper equation's Taichi stage against its NumPy stage, one equation at a time.

The two backends implement the same stages independently (``backends/taichi/stages.py``,
``backends/numpy/stages.py``; docs/equations.md maps them). Here a small test kernel calls every
Taichi stage on a random state of a random graph and the NumPy stage is evaluated on the same
arrays: the values must agree to rounding (1e-13; the operations are the same, so they are in
practice bitwise equal). The whole-run tests (test_crossval) check the stages composed.
"""


import numpy as np
import pytest

from ti_encircle.backends.numpy import stages as S
from ti_encircle.backends.taichi.engine import ensure_taichi
from ti_encircle.problem.build import INTEGRAL, PHI, SIGMA, build_problem
from ti_encircle.topology import build_topology
from ti_encircle.config import load_config

TOL = dict(rtol=1e-13, atol=1e-13)


def _problem(printed_plus_r: bool):
    cfg = load_config({
        "target": {"p0": [0, 0], "v0": [0.5, 0.2]},
        "leader": {"p0": [-3, 2]},
        "followers": {"count": 12, "init": {"distribution": "uniform_box", "seed": 5}},
        "topology": {"kind": "erdos_renyi", "params": {"p": 0.4, "seed": 2}, "pinned": {"evenly_spaced": 3}},
        "observers": {"target": {"alpha": 1.5, "beta": 0.7}, "leader": {"gamma": 0.9, "kappa": 0.4,
                                                                           "printed_plus_r": printed_plus_r}},
        "controller": {"l": 8.0, "k1": 2.0, "k2": 3.0, "k3": 5.0, "sigma": 1.3},
        "integration": {"scheme": "explicit", "dt": 1e-3, "t_final": 0.01, "record_interval": 5},
    })
    return build_problem(cfg, build_topology(cfg))


_KERNEL = {}


def _kernel():
    """The test kernel (defined after ti.init, once per process)."""
    if "k" in _KERNEL:
        return _KERNEL["k"]
    import taichi as ti

    from ti_encircle.backends.taichi import stages as T
    from ti_encircle.backends.taichi.layout import f64_1, f64_2, f64_3, i32_1, i64_1

    @ti.kernel
    def k_stages(x: f64_3, tg: f64_2, params: f64_3, off: f64_2, indptr: i32_1, indices: i32_1,
                 a0: f64_1, rr: f64_1, dst: f64_3, tdst: f64_2, out_z: f64_2, out_drift: f64_2,
                 out_ref: f64_1, out_e: f64_2, out_ws: f64_3, out_u: f64_2, out_err: f64_2,
                 out_rho: f64_1, rec: i64_1):
        r = rr[0]
        r_sign = rr[1]
        h = rr[2]
        n = x.shape[1]
        for c in ti.static(range(12)):
            out_ref[c] = T.func_reference_state(tg, x, 0, c)
        for i in range(n):
            e = ti.Vector.zero(ti.f64, 6)
            if i == 0:
                e = T.func_leader_errors(x, tg, off, 0)
            else:
                e = T.func_follower_errors(x, params, 0, i)
                z = T.func_observer_residuals(x, tg, indptr, indices, a0, 0, i)
                for c in ti.static(range(12)):
                    out_z[i - 1, c] = z[c]
                    out_drift[i - 1, c] = T.func_observer_drift(x, r, r_sign, 0, i, c)
                out_rho[i - 1] = T.func_observer_stiffness(params, 0, i, z)
                et, el = T.func_observer_errors(x, tg, 0, i)
                out_err[i - 1, 0] = ti.sqrt(et)
                out_err[i - 1, 1] = ti.sqrt(el)
            for c in ti.static(range(6)):
                out_e[i, c] = e[c]
            for c in ti.static(range(2)):
                w, integral, s = T.func_sliding_surface(x, params, 0, i, e, c)
                u = T.func_control_law(e[4 + c], w, r, params[0, i, SIGMA], T.func_sign(s))
                out_ws[i, 0, c] = w
                out_ws[i, 1, c] = s
                out_u[i, c] = u
                T.func_agent_dynamics(x, dst, 0, i, c, u, integral + h * w, r, h)
        T.func_target_dynamics(tg, tdst, r, 0, h)
        for k in range(rec.shape[0]):
            rec[k] = T.func_record_index(k, rec.shape[0] - 1, 7)

    _KERNEL["k"] = k_stages
    return k_stages


@pytest.fixture(scope="module", params=[False, True], ids=["corrected_r", "printed_plus_r"])
def stages(request):
    """Both sides' stage values on one random state."""
    ensure_taichi("cpu")
    pb = _problem(request.param)
    rng = np.random.default_rng(7)
    n, m = pb.n_agents, pb.n_followers
    x = rng.normal(scale=3.0, size=(1, n, 20))
    tg = rng.normal(size=(1, 6))
    h = 1e-3
    arrays = dict(
        dst=np.zeros((1, n, 20)), tdst=np.zeros((1, 6)), out_z=np.zeros((m, 12)),
        out_drift=np.zeros((m, 12)), out_ref=np.zeros(12), out_e=np.zeros((n, 6)),
        out_ws=np.zeros((n, 2, 2)), out_u=np.zeros((n, 2)), out_err=np.zeros((m, 2)),
        out_rho=np.zeros(m), rec=np.zeros(23, dtype=np.int64))
    _kernel()(x, tg, np.ascontiguousarray(pb.params), np.ascontiguousarray(pb.leader_offset),
              pb.indptr.astype(np.int32), pb.indices.astype(np.int32), pb.a0.astype(np.float64),
              np.array([pb.r, pb.leader_r_sign, h]), *arrays.values())
    return pb, S.Coefficients(pb), x[0], tg[0], h, arrays


def test_reference_state_10(stages):
    pb, co, x, tg, h, out = stages
    np.testing.assert_array_equal(out["out_ref"], S.reference_state(tg, x[0]))


def test_observer_residuals_9_16(stages):
    pb, co, x, tg, h, out = stages
    z = S.observer_residuals(co.h, co.a0, x[1:, PHI:INTEGRAL], S.reference_state(tg, x[0]))
    np.testing.assert_allclose(out["out_z"], z, **TOL)
    rho = S.observer_stiffness(z, co.gain2, co.row_abs_sum_max)
    assert out["out_rho"].max() * co.row_abs_sum_max == pytest.approx(rho, rel=1e-13)


def test_observer_drift_9_16(stages):
    pb, co, x, tg, h, out = stages
    np.testing.assert_allclose(out["out_drift"], S.observer_drift(x[1:, PHI:INTEGRAL], co.drift_coef), **TOL)


def test_leader_errors_18(stages):
    pb, co, x, tg, h, out = stages
    np.testing.assert_allclose(out["out_e"][0], S.leader_errors(x, tg, co.leader_offset6), **TOL)


def test_follower_errors_19(stages):
    pb, co, x, tg, h, out = stages
    np.testing.assert_allclose(out["out_e"][1:], S.follower_errors(x, co.cos6, co.sin6), **TOL)


def test_sliding_surface_20_and_control_21(stages):
    pb, co, x, tg, h, out = stages
    e = S.tracking_errors(x, tg, co.leader_offset6, co.cos6, co.sin6)
    s, w = S.sliding_surface(e, x[:, INTEGRAL:INTEGRAL + 2], co.k1, co.k2, co.k3)
    np.testing.assert_allclose(out["out_ws"][:, 0], w, **TOL)
    np.testing.assert_allclose(out["out_ws"][:, 1], s, **TOL)
    np.testing.assert_allclose(out["out_u"], S.control_law(e, w, s, co.r, co.sigma_over_r), **TOL)


def test_dynamics_1_2(stages):
    pb, co, x, tg, h, out = stages
    e = S.tracking_errors(x, tg, co.leader_offset6, co.cos6, co.sin6)
    s, w = S.sliding_surface(e, x[:, INTEGRAL:INTEGRAL + 2], co.k1, co.k2, co.k3)
    u = S.control_law(e, w, s, co.r, co.sigma_over_r)
    dx = np.zeros_like(x)
    S.agent_dynamics(x, u, co.r, dx)
    np.testing.assert_allclose(out["dst"][0][:, 0:6], x[:, 0:6] + h * dx[:, 0:6], **TOL)
    np.testing.assert_allclose(out["dst"][0][:, INTEGRAL:INTEGRAL + 2], x[:, INTEGRAL:INTEGRAL + 2] + h * w, **TOL)
    np.testing.assert_allclose(out["tdst"][0], tg + h * S.target_dynamics(tg, co.r), **TOL)


def test_observer_errors(stages):
    pb, co, x, tg, h, out = stages
    terr, lerr = S.observer_errors(x, S.reference_state(tg, x[0]))
    np.testing.assert_allclose(out["out_err"][:, 0], terr, **TOL)
    np.testing.assert_allclose(out["out_err"][:, 1], lerr, **TOL)


def test_record_index_rule(stages):
    *_, out = stages
    # steps 0, 7, 14, 21 and the last step (22), which is off the interval
    expect = [k // 7 if k % 7 == 0 else (k // 7 + 1 if k == 22 else -1) for k in range(23)]
    assert out["rec"].tolist() == expect
    assert sorted(set(expect) - {-1}) == [0, 1, 2, 3, 4]
