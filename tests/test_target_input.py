"""Tests of the maneuvering target (ti_encircle.features.target_input.model), the rotating slots
(ti_encircle.features.rotation.model), the gain margins (ti_encircle.features.target_input.margins) and the
configuration pieces (ti_encircle.features.target_input.config); docs/maneuver.md derives what they check."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ti_encircle.features.target_input import margins as mm
from ti_encircle.features.rotation import model as rs
from ti_encircle.features.target_input import model as ti
from ti_encircle.backends.numpy.stages import target_dynamics as target_derivative

R_PAPER = 5.6956
RS = (1.0, R_PAPER, 20.0)
X0 = np.array([1.0, -2.0, 0.5, 0.2, 0.3, -0.4])  # not on any input's particular solution
SPECS = {
    "constant": {"constant": [0.4, -0.25]},
    "sinusoid": {"sinusoid": {"amplitude": [0.5, 0.3], "omega": 1.3, "phase": [0.2, -1.0]}},
    "circle": {"circle": {"speed": 1.5, "radius": 4.0}},
    "circle_cw": {"circle": {"speed": 1.0, "radius": 2.5, "direction": "cw"}},
    "piecewise": {"piecewise": [{"t": 0.7, "u": [0.5, 0.0]}, {"t": 2.0, "u": [-0.3, 0.8]},
                                {"t": 3.1, "u": [0.0, 0.0]}]},
    "piecewise_at_0": {"piecewise": [{"t": 0.0, "u": [0.2, -0.1]}, {"t": 1.5, "u": [-0.4, 0.3]}]},
}


def integrate(enc, r, x0, t_eval):
    """solve_ivp of p' = v, v' = a, a' = -r a + r u_T(t); a piecewise input segment by segment
    (restarted at every knot, where u jumps), each segment with its held value."""
    t_end = float(t_eval[-1])
    cuts = [0.0, t_end]
    if enc.kind == ti.KIND_PIECEWISE:
        cuts = sorted({0.0, t_end, *(float(k) for k in enc.knots[:, 0] if 0 < k < t_end)})
    out = np.empty((len(t_eval), 6))
    x = np.asarray(x0, float)
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        if enc.kind == ti.KIND_PIECEWISE:
            u_seg = ti.input_value(enc, lo)  # held from lo on (right-continuous)
            f = lambda t, y, u=u_seg: ti.target_rhs(y, u, r)  # noqa: E731
        else:
            f = lambda t, y: ti.target_rhs(y, ti.input_value(enc, t), r)  # noqa: E731
        sol = solve_ivp(f, (lo, hi), x, method="DOP853", rtol=1e-13, atol=1e-14,
                        dense_output=True)
        sel = (t_eval >= lo) & (t_eval <= hi)
        out[sel] = sol.sol(t_eval[sel]).T
        x = sol.y[:, -1]
    return out


@pytest.mark.parametrize("r", RS)
@pytest.mark.parametrize("name", sorted(SPECS))
def test_closed_form_matches_solve_ivp(name, r):
    enc = ti.encode_input(SPECS[name], r, p0=X0[0:2], v0=X0[2:4])
    t = np.linspace(0.0, 6.0, 61)
    exact = ti.target_trajectory(enc, r, X0, t)
    num = integrate(enc, r, X0, t)
    scale = np.max(np.abs(num), axis=0)  # per column: p, v and a have their own magnitudes
    np.testing.assert_allclose(exact, num, rtol=1e-10, atol=1e-10 * scale.max())


def test_closed_form_holds_the_ode_at_the_samples():
    """d/dt of the closed form equals the right-hand side (central differences), every kind."""
    h = 1e-5
    t = np.linspace(0.05, 5.0, 40) + 1e-3  # off the knots
    for name, spec in SPECS.items():
        enc = ti.encode_input(spec, R_PAPER, p0=X0[0:2], v0=X0[2:4])
        d = (ti.target_trajectory(enc, R_PAPER, X0, t + h)
             - ti.target_trajectory(enc, R_PAPER, X0, t - h)) / (2 * h)
        x = ti.target_trajectory(enc, R_PAPER, X0, t)
        rhs = np.array([ti.target_rhs(xi, ti.input_value(enc, ti_), R_PAPER)
                        for xi, ti_ in zip(x, t)])
        np.testing.assert_allclose(d, rhs, atol=1e-6, err_msg=name)


def test_zero_input_is_the_current_target():
    """u_T = 0: the derivative is the reference's target_derivative bit for bit, and the code's
    explicit Euler target (backends/numpy and backends/taichi stages: T+ = T + h f_T(T))
    converges at first order to the closed form."""
    none = ti.encode_input(None, R_PAPER)
    zero = ti.encode_input({"constant": [0.0, 0.0]}, R_PAPER)
    for x in (X0, np.array([0.0, 0.0, 0.5, 0.2, 0.0, 0.0]), -X0):
        assert np.array_equal(ti.target_rhs(x, ti.input_value(none, 0.3), R_PAPER),
                              target_derivative(x, R_PAPER))
    t_end = 2.0
    exact = ti.target_trajectory(none, R_PAPER, X0, [t_end])[0]
    np.testing.assert_allclose(ti.target_trajectory(zero, R_PAPER, X0, [t_end])[0], exact,
                               rtol=1e-14, atol=1e-15)
    errs = []
    for n in (2000, 4000):
        h = t_end / n
        x = X0.copy()
        for _ in range(n):
            x = x + h * target_derivative(x, R_PAPER)
        errs.append(np.max(np.abs(x - exact)))
    assert 1.9 < errs[0] / errs[1] < 2.1  # first order: the error is Euler's, not the formula's
    assert errs[1] < 1e-3


def test_free_response_closed_form_by_hand():
    """The paper's default target: a0 = 0 -> straight line; a0 != 0 -> a kick decaying as e^-rt."""
    t = np.array([0.0, 1.0, 30.0])
    x = ti.free_response([0, 0, 0.5, 0.2, 0, 0], R_PAPER, t)
    np.testing.assert_allclose(x[:, 0], 0.5 * t)
    np.testing.assert_allclose(x[:, 5], 0.0)
    x = ti.free_response([0, 0, 0, 0, 1.0, 0], 2.0, [1.0])[0]
    np.testing.assert_allclose(x[[0, 2, 4]], [(2 - 1 + math.exp(-2)) / 4, (1 - math.exp(-2)) / 2,
                                              math.exp(-2)], rtol=1e-14)


@pytest.mark.parametrize("direction", ["ccw", "cw"])
@pytest.mark.parametrize("r", RS)
def test_circle_from_its_pure_initial_state_stays_on_the_circle(r, direction):
    p0, heading_v = np.array([1.0, 2.0]), np.array([0.3, -0.4])
    speed, radius = 2.0, 3.0
    v0, a0 = ti.circle_initial_state(p0, heading_v, speed, radius, direction)
    assert np.isclose(np.linalg.norm(v0), speed)
    assert np.isclose(np.linalg.norm(a0), speed**2 / radius)
    assert np.allclose(v0 / speed, heading_v / np.linalg.norm(heading_v))
    spec = {"circle": {"speed": speed, "radius": radius, "direction": direction}}
    enc = ti.encode_input(spec, r, p0=p0, v0=v0)
    center, _, big_omega = ti.circle_geometry(p0, v0, speed, radius, direction)
    t = np.linspace(0.0, 20.0, 401)
    x = ti.target_trajectory(enc, r, np.r_[p0, v0, a0], t)
    np.testing.assert_allclose(np.linalg.norm(x[:, 0:2] - center, axis=1), radius, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(x[:, 2:4], axis=1), speed, rtol=1e-12)
    cross = (x[:, 0] - center[0]) * x[:, 3] - (x[:, 1] - center[1]) * x[:, 2]
    assert np.all(np.sign(cross) == np.sign(big_omega))  # turning the requested way
    drift = ti.circle_drift_velocity(p0, v0, a0, speed, radius, r, direction)
    np.testing.assert_allclose(drift, 0.0, atol=1e-14)
    # |u| of the pure circle: (V^2 / R) sqrt(1 + (V / (R r))^2), on both axes
    want = speed**2 / radius * math.sqrt(1 + (speed / (radius * r)) ** 2)
    np.testing.assert_allclose(ti.input_sup(enc), [want, want], rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(ti.input_value(enc, t), axis=1), want, rtol=1e-12)


def test_circle_from_rest_drifts_as_predicted():
    """Started off the circle (a0 = 0, the default), the path is the circle moving at
    v0 - v_c + (a0 - a_c) / r after the transient."""
    p0, v0, a0 = np.zeros(2), np.array([1.0, 0.0]), np.zeros(2)
    enc = ti.encode_input({"circle": {"speed": 1.0, "radius": 5.0}}, R_PAPER, p0=p0, v0=v0)
    drift = ti.circle_drift_velocity(p0, v0, a0, 1.0, 5.0, R_PAPER)
    np.testing.assert_allclose(drift, [0.0, -1.0 / (5.0 * R_PAPER)], atol=1e-15)  # V^2/(R r) out
    center, _, _ = ti.circle_geometry(p0, v0, 1.0, 5.0)
    t = np.linspace(5.0, 40.0, 50)
    x = ti.target_trajectory(enc, R_PAPER, np.r_[p0, v0, a0], t)
    da = a0 - ti.circle_initial_state(p0, v0, 1.0, 5.0)[1]
    moved = center + drift * t[:, None] - da / R_PAPER**2
    np.testing.assert_allclose(np.linalg.norm(x[:, 0:2] - moved, axis=1), 5.0, rtol=1e-9)


def test_input_values_and_sups():
    enc = ti.encode_input(SPECS["piecewise"], R_PAPER)
    np.testing.assert_array_equal(ti.input_value(enc, [0.0, 0.69, 0.7, 1.99, 2.0, 3.1, 9.0]),
                                  [[0, 0], [0, 0], [0.5, 0], [0.5, 0], [-0.3, 0.8], [0, 0], [0, 0]])
    np.testing.assert_array_equal(ti.input_sup(enc), [0.5, 0.8])
    np.testing.assert_array_equal(ti.input_sup(enc, t_final=1.0), [0.5, 0.0])
    enc = ti.encode_input(SPECS["sinusoid"], R_PAPER)
    np.testing.assert_array_equal(ti.input_sup(enc), [0.5, 0.3])
    tt = np.linspace(0.0, 0.5, 200001)
    np.testing.assert_allclose(ti.input_sup(enc, t_final=0.5),
                               np.max(np.abs(ti.input_value(enc, tt)), axis=0), rtol=1e-9)
    np.testing.assert_array_equal(ti.input_sup(ti.encode_input({"constant": [-0.4, 0.1]}, 1.0)),
                                  [0.4, 0.1])
    np.testing.assert_array_equal(ti.input_sup(ti.encode_input(None, 1.0)), [0.0, 0.0])


@pytest.mark.parametrize("name", sorted(SPECS) + ["none"])
def test_array_encoding_round_trips(name):
    spec = SPECS.get(name)
    enc = ti.encode_input(spec, R_PAPER, p0=X0[0:2], v0=X0[2:4])
    arrays = enc.as_arrays()
    assert arrays["input_kind"].dtype == np.int32 and arrays["input_coef"].shape == (7,)
    assert arrays["input_knots"].ndim == 2 and arrays["input_knots"].shape[1] == 3
    back = ti.InputEncoding.from_arrays(**arrays)
    assert back == enc
    t = np.linspace(0.0, 4.0, 33)
    np.testing.assert_array_equal(ti.input_value(back, t), ti.input_value(enc, t))


def test_encoding_refuses_bad_arrays():
    with pytest.raises(ValueError, match="strictly increasing"):
        ti.InputEncoding(ti.KIND_PIECEWISE, np.zeros(7), [[1.0, 0, 0], [1.0, 1, 1]])
    with pytest.raises(ValueError, match="kind code"):
        ti.InputEncoding(7, np.zeros(7), np.zeros((1, 3)))


# ----------------------------------------------------------------------------- rotation
def test_rotating_offset_derivatives_and_feedforward():
    l, th0, w, r = 2.0, math.pi / 5, 0.7, R_PAPER
    t = np.linspace(0.0, 10.0, 101)
    d = rs.leader_offset_derivatives(l, th0, w, t)
    h = 1e-5
    for k in range(3):  # each row is the derivative of the one before
        num = (rs.leader_offset_derivatives(l, th0, w, t + h)[:, k]
               - rs.leader_offset_derivatives(l, th0, w, t - h)[:, k]) / (2 * h)
        np.testing.assert_allclose(num, d[:, k + 1], atol=1e-8)
    f = rs.rotation_feedforward(d[:, 0], w, r)
    np.testing.assert_allclose(f, (d[:, 3] + r * d[:, 2]) / r, atol=1e-14)
    np.testing.assert_allclose(r * np.linalg.norm(f, axis=1), rs.feedforward_amplitude(l, w, r))
    assert np.array_equal(rs.rotation_feedforward(d[:, 0], 0.0, r), np.zeros_like(f))
    ang = rs.slot_angles_at(th0, 5, w, t)
    np.testing.assert_allclose(np.diff(ang, axis=1), 2 * math.pi / 5)
    np.testing.assert_allclose(ang[:, 0], th0 + w * t)
    from ti_encircle.core.theory import slot_angles

    assert np.array_equal(rs.slot_angles_at(th0, 5, 0.0, t)[7], slot_angles(th0, 5))


def test_feedforward_makes_the_rotating_slot_an_exact_solution():
    """An agent of (1) started on its rotating slot of a target under a circle input, with the
    input u = u_T + f, stays on the slot exactly: the derivation of 3.2."""
    r, l, th0, w = R_PAPER, 2.0, 0.3, 0.9
    p0, v0 = np.zeros(2), np.array([1.0, 0.5])
    v0c, a0c = ti.circle_initial_state(p0, v0, 1.2, 4.0)
    enc = ti.encode_input({"circle": {"speed": 1.2, "radius": 4.0}}, r, p0=p0, v0=v0c)
    xt0 = np.r_[p0, v0c, a0c]
    d0 = rs.leader_offset_derivatives(l, th0, w, 0.0)
    xa0 = xt0 + np.r_[d0[0], d0[1], d0[2]]

    def rhs(t, x):
        d = rs.leader_offset_derivatives(l, th0, w, t)
        u = ti.input_value(enc, t) + rs.rotation_feedforward(d[0], w, r)
        return ti.target_rhs(x, u, r)

    t = np.linspace(0.0, 8.0, 41)
    sol = solve_ivp(rhs, (0.0, 8.0), xa0, method="DOP853", rtol=1e-12, atol=1e-13, t_eval=t)
    d = rs.leader_offset_derivatives(l, th0, w, t)
    want = ti.target_trajectory(enc, r, xt0, t) + np.concatenate([d[:, 0], d[:, 1], d[:, 2]],
                                                                 axis=1)
    np.testing.assert_allclose(sol.y.T, want, atol=1e-9)


# ----------------------------------------------------------------------------- margins
def test_margin_values():
    beta = np.vstack([np.full(4, 9.0), np.full(4, 9.0), np.arange(1.0, 5.0)])  # a level: 1..4
    assert mm.target_observer_margin(beta, 5.0, [0.1, 0.05]) == pytest.approx(2.0)
    assert mm.target_observer_margin(beta, 5.0, [0.0, -0.4]) == pytest.approx(0.5)
    assert mm.target_observer_margin(2.0, 5.0, [0.0, 0.0]) == math.inf
    assert mm.controller_margin([1.0, 2.0, 3.0], 5.0, [0.1, 0.0]) == pytest.approx(2.0)
    ff = rs.feedforward_amplitude(2.0, 0.5, 5.0)
    assert ff == pytest.approx(0.25 * 2.0 * math.sqrt(25.25))
    assert mm.leader_observer_margin(0.5, 5.0, [0.1, 0.0], 2.0, 0.5) == pytest.approx(
        0.5 / (0.5 + ff))
    assert mm.leader_observer_margin(0.5, 5.0, [0.0, 0.0]) == math.inf


def test_forced_fixed_time_bound():
    from ti_encircle.core.theory import t1_max

    alpha = np.ones((3, 4))
    beta = np.full((3, 4), 2.0)
    assert mm.t1_max_forced(0.2, 5, alpha, beta, 5.0, [0.0, 0.0]) == pytest.approx(
        t1_max(0.2, 5, alpha, beta))
    reduced = beta.copy()
    reduced[2] = 1.0  # 2 - 5 * 0.2
    assert mm.t1_max_forced(0.2, 5, alpha, beta, 5.0, [0.2, 0.1]) == pytest.approx(
        t1_max(0.2, 5, alpha, reduced))
    assert mm.t1_max_forced(0.2, 5, alpha, beta, 5.0, [0.4, 0.0]) == math.inf


def _a_level_error(beta_a, u, r=R_PAPER, alpha=1.0, t_end=2.0, dt=5e-5):
    """The a-level error of (9) on the path 1-2 pinned at 1 under a constant target input:
    e' = -r e - alpha sig^2(H e) - beta sign(H e) - r u 1, explicit Euler from e = 0.3."""
    h = np.array([[2.0, -1.0], [-1.0, 1.0]])
    beta_a = np.asarray(beta_a, float)
    e = np.full(2, 0.3)
    for _ in range(int(t_end / dt)):
        z = h @ e
        e = e + dt * (-r * e - alpha * z * np.abs(z) - beta_a * np.sign(z) - r * u)
    return np.abs(e).max()


def test_margin_is_the_condition_of_the_a_level():
    """Above the margin (beta_a,min > r|u|) the a-level error of (9) reaches zero (to Euler's
    band, ~dt * (beta + r|u|)); below it for one follower only, it cannot."""
    u = 2.0 / R_PAPER  # r u = 2
    assert mm.target_observer_margin([3.0, 3.0], R_PAPER, [u, 0]) > 1
    assert _a_level_error([3.0, 3.0], u) < 1e-3
    assert mm.target_observer_margin([1.0, 3.0], R_PAPER, [u, 0]) < 1
    assert _a_level_error([1.0, 3.0], u) > 5e-2
    # and it is sharp: 5 % either side of the margin (measured: 1.2e-4 against 1.8e-2)
    assert _a_level_error([2.1, 2.1], u) < 1e-3
    assert _a_level_error([1.9, 1.9], u) > 5e-3


# ----------------------------------------------------------------------------- config pieces
def _config_errors(overrides):
    from ti_encircle.config import load_config
    from ti_encircle.errors import ConfigError

    with pytest.raises(ConfigError) as exc:
        load_config(PAPER_YAML, overrides=overrides)
    return [e.split(" (from override")[0] for e in exc.value.errors
            if e.startswith(("target", "controller"))]


PAPER_YAML = str(__import__("pathlib").Path(__file__).resolve().parent.parent / "configs" / "paper.yaml")


def test_config_models_and_messages():
    from ti_encircle.config import load_config
    from ti_encircle.features.target_input.config import TargetInput

    cfg = load_config(PAPER_YAML, overrides=[
        "target.input={sinusoid: {amplitude: [0.1, 0.2], omega: 1.0}}"])
    assert cfg.target.input.spec() == {"sinusoid": {"amplitude": [0.1, 0.2], "omega": 1.0,
                                                    "phase": [0.0, 0.0]}}
    assert isinstance(cfg.target.input, TargetInput)
    assert load_config(PAPER_YAML).target.input is None
    assert load_config(PAPER_YAML).controller.omega == 0.0
    errs = _config_errors(["target.input={circle: {speed: -1, radius: 2}}"])
    assert errs == ["target.input.circle.speed: must be > 0, got -1"]
    errs = _config_errors(["target.input={piecewise: [{t: 1.0, u: [0, 0]}, {t: 0.5, u: [1, 1]}]}"])
    assert errs and errs[0].startswith("target.input.piecewise[1].t: knot times must increase")
    errs = _config_errors(["target.input={spiral: {}}"])
    assert errs == ["target.input.spiral: unknown key (valid keys: constant, sinusoid, circle, "
                    "piecewise)"]
    errs = _config_errors(["target.input={constant: [1, 2], circle: {speed: 1, radius: 2}}"])
    assert len(errs) == 1 and errs[0].startswith("target.input: give exactly one of constant")
    assert _config_errors(["target.input={constant: [1, 2, 3]}"]) == [
        "target.input.constant: expected a 2-vector [x, y], got 3 values"]
    assert _config_errors(["target.input={piecewise: []}"]) == [
        "target.input.piecewise: give at least one knot, e.g. [{t: 0.0, u: [0.1, 0.0]}]"]
    assert _config_errors(["controller.omega=fast"]) == [
        "controller.omega: expected a number, got 'fast'"]


def test_validate_prints_the_margin_warning(capsys):
    """The margin warnings reach ``validate`` (and the run's summary, through the scheme choice)."""
    from ti_encircle.cli.main import main

    rc = main(["validate", PAPER_YAML, "--set",
               "target.input={sinusoid: {amplitude: [0.5, 0.5], omega: 1.0}}"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "WARNING: observers.target.beta: the gains cannot dominate the input" in out
    assert "margin 0.35" in out


def test_margin_warnings():
    from ti_encircle.features.target_input import config as mc

    beta = np.ones((3, 4))
    kappa = np.full((3, 4), 0.5)
    sigma = np.ones(5)
    enc = ti.encode_input({"constant": [0.1, 0.0]}, R_PAPER)  # r u = 0.57: beta ok, kappa not
    w = mc.margin_warnings(enc, R_PAPER, beta, kappa, sigma, l=2.0, omega=0.0, t_final=30.0)
    assert len(w) == 1 and w[0].startswith("observers.leader.kappa:")
    assert "margin 0.88" in w[0]
    enc = ti.encode_input({"constant": [0.5, 0.0]}, R_PAPER)  # r u = 2.85: nothing dominates
    w = mc.margin_warnings(enc, R_PAPER, beta, kappa, sigma, l=2.0, omega=0.0, t_final=30.0)
    assert [x.split(":")[0] for x in w] == ["observers.target.beta", "observers.leader.kappa",
                                            "controller.sigma"]
    assert "gains cannot dominate the input" in w[0] and "margin 0.35" in w[0]
    enc = ti.encode_input(None, R_PAPER)
    assert mc.margin_warnings(enc, R_PAPER, beta, kappa, sigma, l=2.0, omega=0.0,
                              t_final=30.0) == []
    w = mc.margin_warnings(enc, R_PAPER, beta, kappa, sigma, l=2.0, omega=0.5, t_final=30.0)
    assert len(w) == 1 and w[0].startswith("observers.leader.kappa:") and "omega" in w[0]


def test_circle_start_warning():
    from ti_encircle.config import load_config
    from ti_encircle.features.target_input import config as mc

    circle = "target.input={circle: {speed: 1.0, radius: 5.0}}"
    tgt = load_config(PAPER_YAML, overrides=["target.v0=[1.0, 0.0]", circle]).target
    w = mc.circle_start_warning(tgt, R_PAPER)
    assert w.startswith("target.input.circle: the target does not start on its circle")
    assert "0.03511 m/s" in w and "target.a0: [0, 0.2]" in w
    pure = load_config(PAPER_YAML, overrides=["target.v0=[1.0, 0.0]", "target.a0=[0.0, 0.2]",
                                               circle]).target
    assert mc.circle_start_warning(pure, R_PAPER) is None
    assert mc.circle_start_warning(load_config(PAPER_YAML).target, R_PAPER) is None


def test_maneuver_md_names_exist():
    """Every ``module.name`` of the new modules that docs/maneuver.md cites exists."""
    import importlib
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "maneuver.md").read_text()
    where = {"target_input.model": "features.target_input.model",
             "target_input.step": "features.target_input.step",
             "target_input.margins": "features.target_input.margins",
             "target_input.config": "features.target_input.config",
             "target_input.taichi": "features.target_input.taichi",
             "rotation.model": "features.rotation.model"}
    names = set(re.findall(r"\b(target_input\.(?:model|step|margins|config|taichi)|rotation\.model)"
                           r"\.(\w+)", text))
    assert len(names) > 10
    for mod, name in names:
        if name == "py":
            continue
        m = importlib.import_module(f"ti_encircle.{where[mod]}")
        assert hasattr(m, name), f"docs/maneuver.md names {mod}.{name}, which does not exist"
    for mod in ("target_input.model", "target_input.step", "target_input.margins", "rotation.model"):
        m = importlib.import_module(f"ti_encircle.features.{mod}")
        assert all(hasattr(m, n) for n in m.__all__)


def test_exact_step_composes_to_the_exact_solution():
    """``target_step.advance_target`` over 4,000 steps of 1e-3 s (a knot inside a step
    included) equals ``target_trajectory`` to rounding; its phi functions match expm1."""
    from ti_encircle.features.target_input.step import advance_target, phi12

    for x in (0.0, 1e-9, 1e-4, 0.0999, 0.1, 0.5, 3.0):
        assert phi12(x)[0] == pytest.approx(-np.expm1(-x), rel=1e-14, abs=1e-300)
    for x in (0.01, 0.0999, 0.1, 0.5, 3.0):  # where x + expm1(-x) is itself accurate
        assert phi12(x)[1] == pytest.approx(x + np.expm1(-x), rel=1e-12)
    assert phi12(1e-4)[1] == pytest.approx(1e-8 / 2 - 1e-12 / 6 + 1e-16 / 24, rel=1e-14)
    x0 = np.array([0.0, 0.0, 0.5, 0.2, 0.0, 0.0])
    for spec in ({"constant": [0.1, -0.05]},
                 {"sinusoid": {"amplitude": [0.1, 0.05], "omega": 1.5, "phase": [0.3, 0.0]}},
                 {"circle": {"speed": 1.0, "radius": 10.0}},
                 {"piecewise": [{"t": 0.5, "u": [0.1, 0.0]}, {"t": 1.2345, "u": [-0.1, 0.05]}]}):
        enc = ti.encode_input(spec, R_PAPER, x0[0:2], x0[2:4])
        x = x0.copy()
        for k in range(4000):
            x = advance_target(enc, R_PAPER, x, k * 1e-3, 1e-3)
        exact = ti.target_trajectory(enc, R_PAPER, x0, [4.0])[0]
        np.testing.assert_allclose(x, exact, rtol=0, atol=1e-11, err_msg=str(spec))
