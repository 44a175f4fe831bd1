"""Avoidance that works on the crowded start of issue #11 (docs/collisions.md, "What avoidance does").

The crowded start (60 followers and the leader on a jittered lattice 0.4 m apart in a 3 m box,
the target at its centre, observers started at zero, implicit scheme) has no collision at any
step with slots 0.8 m apart and ``safety: {radius: 0.5, gain: 20, damping: 60}``, and with the
issue's slots 0.4 m apart and ``{radius: 0.35, gain: 40, damping: 100}`` (the integral of (20)
held while pushed, the default), while the same runs without ``safety`` collide. The quick
variant stops at 8 s (the run without avoidance collides from 0.6 s on); the slow one runs to
60 s and checks that the ring is reached. Taichi (both launches) and the NumPy reference agree
on runs with the damping term and the held integral.
"""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle.backends.numpy.driver import run_reference_raw

from crowded import AVOIDING, AVOIDING_04, COLL_KEYS, crowded_raw, engine_cls, problem_of as _problem  # noqa: F401


def _crowded(safety, t_final, spacing=0.8):
    raw = crowded_raw(safety is not None, t_final=t_final, spacing=spacing)
    if safety is not None:
        raw["safety"] = dict(safety)
    return _problem(raw)


def _ring_error(cfg, run):
    fs = run.final_state[0]
    tg = run.target[0, -1]
    return float(np.abs(np.hypot(fs[:, 0] - tg[0], fs[:, 1] - tg[1]) - cfg.controller.l).max())


@pytest.mark.parametrize("spacing, safety", [(0.8, AVOIDING), (0.4, AVOIDING_04)])
@pytest.mark.parametrize("t_final", [8.0, pytest.param(60.0, marks=pytest.mark.slow)])
def test_crowded_start_collides_without_avoidance_and_not_with_it(engine_cls, t_final, spacing,
                                                                 safety):
    cfg, pb = _crowded(None, t_final, spacing)
    off = engine_cls().run_raw(pb).stats_dict(0)
    assert off["collision_steps"] > 100 and off["collision_first_step"] > 0
    cfg, pb = _crowded(safety, t_final, spacing)
    run = engine_cls().run_raw(pb)
    on = run.stats_dict(0)
    assert on["collision_steps"] == 0 and on["collision_first_step"] == -1
    assert on["collision_max_pairs"] == 0
    assert on["collision_min_distance"] >= 0.2  # never two radii apart or closer
    if t_final >= 60.0:  # and the ring is reached: every agent within 1 cm of the radius
        assert _ring_error(cfg, run) < 0.01


def test_held_integral_is_what_lets_the_ring_form(engine_cls):
    # without holding the integral of (20) the same push leaves the agents off the ring at 30 s
    # (the integral winds up against the push while the crowd is packed)
    free = dict(AVOIDING, hold_integral=False, radius=0.38)
    held = dict(AVOIDING, radius=0.38)
    cfg, pb = _crowded(free, 30.0)
    err_free = _ring_error(cfg, engine_cls().run_raw(pb))
    cfg, pb = _crowded(held, 30.0)
    err_held = _ring_error(cfg, engine_cls().run_raw(pb))
    assert err_held < err_free


@pytest.mark.parametrize("hold", [True, False])
def test_taichi_and_numpy_agree_with_damping(engine_cls, hold):
    raw = crowded_raw(True, t_final=1.5, scheme="explicit")
    raw["safety"] = {"radius": 0.38, "gain": 20.0, "damping": 60.0, "hold_integral": hold}
    cfg, pb = _problem(raw)
    ref = run_reference_raw(pb)
    want = {k: ref.stats_dict(0)[k] for k in COLL_KEYS}
    for launch in ("fused_loop", "per_step"):
        got = engine_cls(launch=launch).run_raw(pb)
        assert {k: got.stats_dict(0)[k] for k in COLL_KEYS} == pytest.approx(want, rel=1e-9)
        np.testing.assert_allclose(got.final_state, ref.final_state, rtol=0, atol=1e-8)
        np.testing.assert_allclose(got.u, ref.u, rtol=0, atol=1e-8)
    # the damping changed the run
    raw["safety"] = {"radius": 0.38, "gain": 20.0, "hold_integral": hold}
    plain = engine_cls().run_raw(_problem(raw)[1])
    assert np.abs(plain.u - ref.u).max() > 1e-3


def test_taichi_and_numpy_agree_on_implicit_damped_runs(engine_cls):
    raw = crowded_raw(True, t_final=1.0, scheme="implicit", count=12)
    raw["safety"] = {"radius": 0.38, "gain": 20.0, "damping": 60.0}
    cfg, pb = _problem(raw)
    ref = run_reference_raw(pb)
    got = engine_cls().run_raw(pb)
    a, b = got.stats_dict(0), ref.stats_dict(0)
    assert a["collision_pair_i"] == b["collision_pair_i"]
    assert a["collision_steps"] == b["collision_steps"]
    np.testing.assert_allclose(got.final_state[..., :6], ref.final_state[..., :6], rtol=0, atol=1e-7)
    np.testing.assert_allclose(got.final_state[..., 18:20], ref.final_state[..., 18:20], rtol=0,
                               atol=1e-7)  # the integral of (20), held in both
