"""The disturbance feature (issue #25's worked example): a bounded input disturbance d_i(t).

Its draws are bounded by d̄ for every kind, have the stated shape in time (fixed, turning at
omega, held over a period), come from the member's stream, act on the run, and are refused with a
clear message when the section is wrong. That the Taichi engine equals the NumPy reference with it
is a cell of tests/test_conformance.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError
from ti_encircle.features.disturbance.config import KINDS, DisturbanceConfig
from ti_encircle.features.disturbance.numpy import disturbance
from ti_encircle.features.disturbance.spec import spec_from_config

PAPER = "configs/paper.yaml"


def _spec(**kw):
    return spec_from_config(DisturbanceConfig(**{"bound": 0.4, "seed": 7, **kw}))


@pytest.mark.parametrize("kind", KINDS)
def test_every_draw_is_within_the_bound(kind):
    spec = _spec(kind=kind, period=0.05, omega=2.0)
    d = np.stack([disturbance(spec, 0, t, 50) for t in np.linspace(0.0, 3.0, 301)])
    norms = np.hypot(d[..., 0], d[..., 1])
    assert norms.max() <= 0.4 * (1 + 1e-15)
    if kind != "random":  # on the circle of radius d̄
        np.testing.assert_allclose(norms, 0.4, rtol=1e-15)


def test_constant_is_fixed_and_differs_between_agents():
    spec = _spec(kind="constant")
    a, b = disturbance(spec, 0, 0.0, 20), disturbance(spec, 0, 7.3, 20)
    np.testing.assert_array_equal(a, b)
    assert len({tuple(np.round(v, 12)) for v in a}) == 20


def test_sinusoid_turns_at_omega():
    spec = _spec(kind="sinusoid", omega=1.5)
    a, b = disturbance(spec, 0, 0.0, 10), disturbance(spec, 0, 1.0, 10)
    turned = np.arctan2(b[:, 1], b[:, 0]) - np.arctan2(a[:, 1], a[:, 0])
    np.testing.assert_allclose(np.mod(turned, 2 * math.pi), 1.5, atol=1e-12)


def test_random_is_held_over_its_period_and_fills_the_disk():
    spec = _spec(kind="random", period=0.1)
    np.testing.assert_array_equal(disturbance(spec, 0, 0.21, 5), disturbance(spec, 0, 0.29, 5))
    assert not np.array_equal(disturbance(spec, 0, 0.21, 5), disturbance(spec, 0, 0.31, 5))
    d = np.concatenate([disturbance(spec, 0, 0.1 * k + 0.05, 200) for k in range(50)])
    mean_sq = float((d * d).sum(axis=1).mean())  # uniform in the disk: E|d|^2 = d̄^2 / 2
    assert mean_sq == pytest.approx(0.4**2 / 2, rel=0.03)


def test_members_and_seeds_draw_their_own_streams():
    spec = _spec(kind="constant")
    assert not np.array_equal(disturbance(spec, 0, 0.0, 5), disturbance(spec, 1, 0.0, 5))
    assert not np.array_equal(disturbance(spec, 0, 0.0, 5),
                              disturbance(_spec(kind="constant", seed=8), 0, 0.0, 5))
    assert spec.for_members(3).members(2).tolist() == [3, 4]


def test_the_disturbance_acts_and_the_recorded_control_is_the_controllers():
    base = ["integration.t_final=0.5", "integration.scheme=explicit",
            "output.observer_components=false"]
    off = simulate(PAPER, base)
    on = simulate(PAPER, base + ["disturbance={kind: constant, bound: 0.5, seed: 1}"])
    assert on.summary["features"] == ["disturbance"]
    assert np.max(np.abs(on.agents - off.agents)) > 1e-4  # the plant felt it
    # u is (21) of the state reached: the same at t = 0, then the controller answers d
    np.testing.assert_array_equal(on.u[0], off.u[0])


@pytest.mark.parametrize("section,where", [
    ("{kind: gust, bound: 0.1}", "disturbance.kind"),
    ("{kind: constant, bound: -1}", "disturbance.bound"),
    ("{kind: random, bound: 0.1, period: 0}", "disturbance.period"),
    ("{bound: 0.1}", "disturbance.kind"),
])
def test_a_bad_section_is_refused_by_path(section, where):
    with pytest.raises(ConfigError) as err:
        load_config(PAPER, [f"disturbance={section}"])
    assert where in str(err.value)
