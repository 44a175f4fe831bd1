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
SHARED_POINTS = ("residuals", "leader_errors", "leader_implicit", "feedforward", "control",
                 "integral_rate", "plant_input", "target_step", "observer_metrics", "record")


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
