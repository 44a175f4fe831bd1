"""The NumPy reference on the features' hooks (issue #25): the schemes name no feature, each
feature's NumPy stage acts at the points its Taichi stage acts at, and the points dispatch as
documented (folds in registry order, one provider at most)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from ti_encircle.backends.numpy.stage import FOLDS, HOST, PROVIDERS, FeatureStages
from ti_encircle.features import registry

ROOT = Path(__file__).resolve().parent.parent
NUMPY_BACKEND = ROOT / "ti_encircle" / "backends" / "numpy"

#: Device points whose Taichi hook has a NumPy twin of the same name (the others are the Taichi
#: side's own: the fused launch's step and sub-step starts, the row-sum provider, which the
#: reference does on the host in ``before_step``).
SHARED_POINTS = ("residuals", "observer_step", "leader_errors", "leader_implicit", "control_law",
                 "feedforward", "control", "integral_rate", "plant_input", "target_step",
                 "observer_metrics", "record")


def test_the_numpy_backend_names_no_feature():
    names = {f.name for f in registry.FEATURES}
    bad = []
    for path in sorted(NUMPY_BACKEND.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            mods = [node.module or ""] if isinstance(node, ast.ImportFrom) else \
                [a.name for a in node.names] if isinstance(node, ast.Import) else []
            bad += [f"{path.name}: imports {m}" for m in mods if set(m.split(".")) & names]
    assert not bad, bad


@pytest.mark.parametrize("feature", [f.name for f in registry.FEATURES if f.taichi],
                         ids=str)
def test_a_numpy_stage_acts_where_the_taichi_stage_does(feature):
    f = registry.by_name(feature)
    device = {p for p in SHARED_POINTS if hasattr(f.taichi_stage(), p)}
    if not device:
        return
    assert f.numpy is not None, f"{feature} has Taichi hooks {sorted(device)} but no NumPy stage"
    numpy_stage = f.numpy_stage()
    missing = sorted(p for p in device if not hasattr(numpy_stage, p))
    assert not missing, f"{feature}'s NumPy stage lacks {missing}"


def test_every_point_is_named_once():
    assert not (set(FOLDS) & set(PROVIDERS) or set(FOLDS) & set(HOST) or
                set(PROVIDERS) & set(HOST))


class _Add:
    def __init__(self, v, log):
        self.v, self.log = v, log

    def control(self, u):
        self.log.append(self.v)
        return u + self.v

    def record(self, ri, x, ref):
        self.log.append(("record", self.v, ri))


class _Provides(_Add):
    def residuals(self, x, target):
        return np.full((1, 12), self.v)


def test_folds_run_in_order_and_providers_replace():
    log = []
    fs = FeatureStages([_Add(1.0, log), _Provides(2.0, log)])
    assert fs.fold("control", np.zeros(2)).tolist() == [3.0, 3.0] and log == [1.0, 2.0]
    fs.each("record", 4, None, None)
    assert log[2:] == [("record", 1.0, 4), ("record", 2.0, 4)]
    assert fs.provider("residuals")(None, None)[0, 0] == 2.0
    assert fs.provider("leader_errors") is None
    u = np.ones(2)
    assert FeatureStages([]).fold("control", u) is u  # no stage: the value itself
    assert FeatureStages([]).raw_fields() == {}


def test_two_providers_of_one_point_are_refused():
    with pytest.raises(ValueError, match="both provide 'residuals'"):
        FeatureStages([_Provides(1.0, []), _Provides(2.0, [])])


def _paper_coefficients():
    from ti_encircle.backends.numpy.stages import Coefficients
    from ti_encircle.config import load_config
    from ti_encircle.problem.build import build_problem
    from ti_encircle.topology import build_topology

    cfg = load_config("configs/paper.yaml", ["integration.scheme=explicit",
                                             "integration.backend=numpy"])
    pb = build_problem(cfg, build_topology(cfg), scheme="explicit")
    x = np.array(pb.state0[0], dtype=np.float64)
    x[1:, 6:18] += np.linspace(-0.5, 0.5, x[1:, 6:18].size).reshape(-1, 12)  # observers off
    return Coefficients(pb), x, np.array(pb.target0[0], dtype=np.float64)


class _CoreLaw:
    """(20)-(21) as a feature would provide them: the core's own formulas."""

    def control_law(self, co, x, e):
        from ti_encircle.backends.numpy.stages import control_law, sliding_surface

        s, w = sliding_surface(e, x[:, 18:20], co.k1, co.k2, co.k3)
        return control_law(e, w, s, co.r, co.sigma_over_r), s, w


class _CoreObserver:
    """(9), (16) as a feature would provide them."""

    def observer_step(self, co, x, z):
        from ti_encircle.backends.numpy.stages import observer_derivatives

        return observer_derivatives(x[1:, 6:18], z, co.gain_sig2, co.gain_sign, co.drift_coef)


class _NoControl:
    def control_law(self, co, x, e):
        zero = np.zeros((x.shape[0], 2))
        return zero, zero, zero


def test_a_provided_law_or_observer_replaces_the_cores():
    from ti_encircle.backends.numpy.explicit import evaluate
    from ti_encircle.backends.numpy.implicit import implicit_step

    co, x, target = _paper_coefficients()
    core = evaluate(x, target, co, 0.0)
    co.features = FeatureStages([_CoreObserver(), _CoreLaw()])
    for a, b in zip(core, evaluate(x, target, co, 0.0)):  # the same formulas: the same bits
        np.testing.assert_array_equal(a, b)
    co.features = FeatureStages([_NoControl()])
    dx, _, u, s, _, _ = evaluate(x, target, co, 0.0)
    assert not u.any() and not s.any() and not dx[:, 18:20].any()
    np.testing.assert_array_equal(dx[:, 4:6], -co.r * x[:, 4:6] + co.r * u)  # (4) with u = 0
    assert np.abs(core[2]).max() > 0.1  # the core's law does act here
    with pytest.raises(ValueError, match="provides 'control_law', which the implicit scheme"):
        implicit_step(x, target, co, None, 1e-3)
