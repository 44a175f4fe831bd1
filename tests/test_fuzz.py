"""Property-based fuzzing: mutated valid configurations give a valid result or a project error.

Hypothesis mutates the paper scenario (types, magnitudes, structure: a value replaced, a key
removed or added, a section replaced by another type) and mutates its YAML text. Every outcome
must be a validated configuration (and, for small ones, a run whose summary is valid JSON) or a
:class:`~ti_encircle.errors.TiEncircleError`: never another exception.

The default profile keeps the suite fast (validation mostly, runs of a few steps on the NumPy
reference); ``-m slow`` runs the same properties with many more examples.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from ti_encircle.config import load_config  # noqa: E402
from ti_encircle.errors import TiEncircleError  # noqa: E402
from ti_encircle.config.safe_yaml import load_yaml_text, read_yaml_file  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "paper.yaml"
BASE = read_yaml_file(PAPER)
# a base that runs in well under a second on the NumPy reference
SMALL = copy.deepcopy(BASE)
SMALL["integration"].update(dt=1e-3, t_final=0.02, record_interval=5, backend="numpy")

FAST = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SLOW = settings(max_examples=1500, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

_NUMBERS = st.one_of(
    st.integers(min_value=-(2**70), max_value=2**70),
    st.sampled_from([0, 1, -1, 2, 3, 4, 5, 2**31, 2**63 - 1, 2**63, 2**64 + 1, 10**9, 10**20]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e-200, 1e308, -1e308, 1e-3, 0.5, 1.5, 2.0, 1e6]),
)
_STRINGS = st.sampled_from(["", "paper", "sqrt", "zero", "1e-3", "1E5", "-2", "nan", ".inf",
                            "ring", "complete", "explicit", "implicit", "numpy", "taichi", "x" * 300,
                            "16GiB", "0B", "auto", "newton_cg", "<<", "\x00", "é"])
_LEAVES = st.one_of(st.none(), st.booleans(), _NUMBERS, _STRINGS)
_VALUES = st.recursive(_LEAVES, lambda kids: st.one_of(
    st.lists(kids, max_size=5), st.dictionaries(st.sampled_from(
        ["p", "v", "a", "first", "k", "r", "seed", "error", "x", "size", "p0"]), kids, max_size=3)),
    max_leaves=8)


def _paths(obj, prefix=()):
    """Every path into a nested dict/list (containers included)."""
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:6]):
            out += _paths(v, prefix + (i,))
    return out


_KEYS = st.sampled_from(["count", "kind", "dt", "t_final", "alpha", "size", "bogus", "r", "seed",
                         "edges", "params", "init", "max_memory", "scheme", "record_interval"])


@st.composite
def mutated(draw, base):
    """The base with 1-3 mutations: replace a value, delete a key, add a key, nest."""
    cfg = copy.deepcopy(base)
    paths = _paths(cfg)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths))
        parent = cfg
        try:
            for p in path[:-1]:
                parent = parent[p]
        except (KeyError, IndexError, TypeError):
            continue
        last = path[-1]
        if not isinstance(parent, (dict, list)):
            continue
        action = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add", "wrap"]))
        try:
            if action == "replace":
                parent[last] = draw(_VALUES)
            elif action == "delete":
                del parent[last]
            elif action == "add" and isinstance(parent, dict):
                parent[draw(_KEYS)] = draw(_VALUES)
            elif action == "wrap":
                parent[last] = [parent[last]] if draw(st.booleans()) else {"x": parent[last]}
        except (KeyError, IndexError, TypeError):
            continue
    return cfg


def _validate_or_error(cfg) -> object | None:
    try:
        return load_config(cfg)
    except TiEncircleError:
        return None


def _small_enough(cfg) -> bool:
    g = cfg.integration
    steps = g.t_final / g.dt
    return (cfg.followers.count <= 12 and steps <= 200 and g.backend == "numpy"
            and cfg.ensemble is None and g.max_substeps <= 10**6 and g.implicit_max_sweeps <= 10**4)


def _run_or_error(cfg, tmp_path: Path) -> None:
    from ti_encircle.results.files import write_json
    from ti_encircle.simulation import simulate

    try:
        res = simulate(cfg)
    except TiEncircleError:
        return
    write_json(tmp_path / "summary.json", res.summary)  # finite, JSON-able
    json.loads((tmp_path / "summary.json").read_text())


def _check(base, data, tmp_path, run: bool) -> None:
    cfg = _validate_or_error(data)
    if cfg is not None and run and _small_enough(cfg):
        _run_or_error(cfg, tmp_path)


@FAST
@given(data=mutated(BASE))
def test_mutated_paper_config_validates_or_says_why(data, tmp_path_factory):
    _check(BASE, data, tmp_path_factory.mktemp("fz"), run=False)


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=mutated(SMALL))
def test_mutated_small_config_runs_or_says_why(data, tmp_path_factory):
    _check(SMALL, data, tmp_path_factory.mktemp("fz"), run=True)


_TEXT = PAPER.read_text(encoding="utf-8")


@st.composite
def mutated_text(draw):
    text = _TEXT
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 20)))
        ins = draw(st.sampled_from(["", "[", "]", "{", "}", ":", " ", "\n", "  ", "- ", "&a ", "*a",
                                    "<<: ", "!!python/object ", "\t", "1e-3", "'", '"', "#",
                                    "? ", "%YAML 1.1\n", "---\n", "...", "\x00", "\ufeff"]))
        text = text[:i] + ins + text[j:]
    return text


@FAST
@given(text=mutated_text())
def test_mutated_yaml_text_parses_or_says_why(text):
    try:
        raw = load_yaml_text(text, "<fuzz>")
    except TiEncircleError:
        return
    if isinstance(raw, dict):
        _validate_or_error(raw)


@pytest.mark.slow
@SLOW
@given(data=mutated(BASE))
def test_mutated_paper_config_many(data, tmp_path_factory):
    _check(BASE, data, tmp_path_factory.mktemp("fz"), run=False)


@pytest.mark.slow
@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(data=mutated(SMALL))
def test_mutated_small_config_runs_many(data, tmp_path_factory):
    _check(SMALL, data, tmp_path_factory.mktemp("fz"), run=True)


def test_fuzz_base_is_valid_and_runs(tmp_path):
    """The properties start from configurations that are valid (else they test nothing)."""
    assert load_config(BASE).followers.count == 4
    cfg = load_config(SMALL)
    assert _small_enough(cfg) and math.isclose(cfg.integration.t_final, 0.02)
    _run_or_error(cfg, tmp_path)
