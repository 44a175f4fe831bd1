"""The conformance matrix (issue #25): every registered feature x scheme x launch x backend.

For each feature of :data:`ti_encircle.features.registry.FEATURES` (a small case of each, the
paper's 5 agents, 0.2 s so that no close encounter amplifies rounding):

* **on**: where the registry accepts the combination, the Taichi engine equals the NumPy
  reference to rounding (1e-9 m, m/s, m/s^2 on every recorded state and input), in both launches;
* **off**: the feature's section at its neutral value gives, bit for bit, the run without it;
* **ensembles**: member 0 of a 2-member ensemble (no perturbation) equals the single run bit for
  bit, so the features' arrays follow the batch axis;
* **refused**: a combination the registry refuses fails with the same message from ``validate``
  and from ``run`` (exit 2), before anything runs.

The cells share their kernel instances with the feature tests (one compile per feature set and
process), so the matrix costs launches, not compiles.
"""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle import simulate
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError
from ti_encircle.features import registry

PAPER = "configs/paper.yaml"
SHORT = ["integration.t_final=0.2", "output.observer_components=false"]

#: feature -> (overrides that turn it on, overrides at its neutral value or None)
CASES = {
    "observer_components": (["output.observer_components=true"], None),
    "communication": (["communication={noise: {std: 0.001, seed: 3}, delay: 0.002, "
                       "loss: {model: bernoulli, p: 0.2, seed: 4}}"],
                      ["communication={delay: 0}"]),
    "dropout": (["communication={dropout: [{follower: 2, t: 0.1}]}"],
                ["communication={dropout: []}"]),
    "switching": (["communication={switching: {kind: schedule, dwell: 0.05, graphs: "
                   "[{kind: ring}, {kind: path}]}}"], None),
    "proximity": (["vehicle={radius: 0.1}", "safety={radius: 0.3, gain: 2.0}"], None),
    # the box binds (|u| reaches 2 m/s^2) and every pair is sensed (the rows, slack here)
    "cbf": (["vehicle={radius: 0.1}",
             "safety={method: cbf, radius: 0.3, max_accel: 0.5, sensing_radius: 8.0}"], None),
    "target_input": (["target.input={sinusoid: {amplitude: [0.1, 0.05], omega: 1.0}}"], None),
    "rotation": (["controller.omega=0.15"], ["controller.omega=0"]),
    "leader_feedforward": (["controller.leader_feedforward=true"],
                           ["controller.leader_feedforward=false"]),
    "disturbance": (["disturbance={kind: random, bound: 0.3, seed: 5, period: 0.05}"],
                    ["disturbance={kind: constant, bound: 0.0}"]),
    # issue 30: the linear baseline (its neutral value: the paper's law), the saturation (binds
    # from t = 0: the paper's |u| starts near 2 m/s^2)
    "linear_law": (["controller.law=linear"], ["controller.law=song2022"]),
    "saturation": (["vehicle={max_accel: 0.5}"], None),
    # the target-enclosing law of Aranda et al. (2021), its Controller 2 (the pattern gyrates)
    "aranda_law": (["controller.law=aranda2021", "controller.aranda2021={delta_alpha: 0.3}"],
                   None),
    # every agent's plant with its own r (30 % around the nominal); spread 0 is the nominal
    "plant_mismatch": (["vehicle={r: {distribution: uniform, spread: 0.3, seed: 1}}"],
                       ["vehicle={r: {distribution: normal, spread: 0, seed: 1}}"]),
    # every agent's law on a noisy measurement of its own p, v, a (an all-zero std is refused)
    "state_noise": (["vehicle={state_noise: {std: {p: 0.01, v: 0.02, a: 0.05}, seed: 3}}"], None),
}
CELLS = [("explicit", "fused_loop"), ("explicit", "per_step"), ("implicit", "auto")]
KEYS = ("agents", "u", "target", "target_obs_error", "leader_obs_error")


def test_every_registered_feature_has_a_case():
    assert set(CASES) == {f.name for f in registry.FEATURES}


def _cfg(feature, scheme, launch, extra=()):
    on, _ = CASES[feature]
    return load_config(PAPER, SHORT + [f"integration.scheme={scheme}",
                                       f"integration.launch={launch}"] + on + list(extra))


def _arrays(res):
    return {k: np.asarray(getattr(res, k)) for k in KEYS}


def _refusal(feature, scheme):
    f = registry.by_name(feature)
    specs = {r: True for r in f.requires}
    specs[feature] = True
    return registry.refusals(specs, scheme)


@pytest.mark.parametrize("scheme,launch", CELLS)
@pytest.mark.parametrize("feature", sorted(CASES))
def test_taichi_equals_numpy_with_the_feature_on(feature, scheme, launch):
    refused = _refusal(feature, scheme)
    if refused:  # at validation or when the problem is built: before anything runs
        with pytest.raises(ConfigError) as run_err:
            simulate(_cfg(feature, scheme, launch))
        assert refused[0] in str(run_err.value)
        return
    cfg = _cfg(feature, scheme, launch)
    ti_res = simulate(cfg)
    np_res = simulate(_cfg(feature, scheme, launch, ["integration.backend=numpy"]))
    assert feature in ti_res.summary["features"]  # the summary names what ran
    for k, a in _arrays(ti_res).items():
        np.testing.assert_allclose(a, _arrays(np_res)[k], rtol=0, atol=1e-9, err_msg=k)


@pytest.mark.parametrize("feature", sorted(k for k, v in CASES.items() if v[1] is not None))
def test_the_neutral_section_is_bit_identical_to_none(feature):
    base = load_config(PAPER, SHORT + ["integration.scheme=explicit"])
    neutral = load_config(PAPER, SHORT + ["integration.scheme=explicit"] + CASES[feature][1])
    a, b = _arrays(simulate(base)), _arrays(simulate(neutral))
    for k in KEYS:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize("feature", sorted(CASES))
def test_ensemble_member_equals_the_single_run(feature):
    cfg = _cfg(feature, "explicit", "fused_loop")
    single = _arrays(simulate(cfg))
    ens = simulate(_cfg(feature, "explicit", "fused_loop", ["ensemble={size: 2, seed: 1}"]))
    for k in ("agents", "u"):
        np.testing.assert_array_equal(np.asarray(getattr(ens, k))[0], single[k], err_msg=k)


@pytest.mark.parametrize("feature", sorted(f.name for f in registry.FEATURES
                                           if "implicit" not in f.schemes))
def test_a_refused_combination_says_the_same_from_validate_and_run(feature, tmp_path, capsys):
    from ti_encircle.cli.main import main

    on, _ = CASES[feature]
    expected = _refusal(feature, "implicit")[0]
    with pytest.raises(ConfigError) as run_err:
        simulate(_cfg(feature, "implicit", "auto"))
    assert expected in str(run_err.value)
    code = main(["validate", PAPER, "--set", "integration.scheme=implicit"]
                + [a for o in SHORT + on for a in ("--set", o)])
    assert code == 2
    assert expected in capsys.readouterr().err
