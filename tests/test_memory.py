"""The memory estimate: within 2x of the measured peak, and a refusal before anything is built.

Peaks are the ``VmHWM`` (peak resident set) of a child process that validates (or runs) one configuration; the
estimate is :func:`ti_encircle.problem.memory.estimate_memory` of the same configuration.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import PEAK_KB_SOURCE
from ti_encircle.problem import memory
from ti_encircle.config import load_config
from ti_encircle.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent

_CHILD = PEAK_KB_SOURCE + """
import json, resource, sys
from ti_encircle.config import load_config
from ti_encircle.problem.memory import limit_override

cfg, stage = json.loads(sys.argv[1]), sys.argv[2]
rc = "ok"
try:
    with limit_override(2**50 if stage != "refuse" else None):
        c = load_config(cfg)
        if stage == "run":
            from ti_encircle.simulation import simulate
            simulate(c).summary
except Exception as exc:  # reported, not raised: the parent asserts on it
    rc = f"{type(exc).__name__}: {exc}"
print(json.dumps({"rc": rc, "maxrss_kb": peak_kb()}))
"""


def _scenario(m: int, kind: str, params=None, steps: int = 2, rec: int = 1, batch: int = 0,
              backend: str = "numpy", scheme: str = "auto") -> dict:
    cfg = {"leader": {"p0": [-3.0, 2.0]},
           "followers": {"count": m, "init": {"distribution": "uniform_disk", "radius": 5.0}},
           "topology": {"kind": kind, "pinned": {"first": 1}, "params": dict(params or {})},
           # gains 1 (not the paper's i): few sub-steps, so a run of large M stays short
           "observers": {"target": {"alpha": 1.0, "beta": 1.0},
                         "leader": {"gamma": 1.0, "kappa": 1.0}},
           "integration": {"dt": 1e-4, "t_final": steps * 1e-4, "record_interval": rec,
                           "backend": backend, "scheme": scheme}}
    if batch:
        cfg["ensemble"] = {"size": batch}
    return cfg


def _estimate(cfg: dict, stage: str = "validate") -> memory.MemoryEstimate:
    """The estimate of a run of ``cfg``; a validation builds no solver, so its scheme's work
    space (the NumPy implicit scheme's colouring) is left out there."""
    g, t = cfg["integration"], cfg["topology"]
    return memory.estimate_memory(cfg["followers"]["count"], t["kind"], t.get("params"),
                                  n_steps=round(g["t_final"] / g["dt"]),
                                  record_interval=g["record_interval"],
                                  batch=cfg.get("ensemble", {}).get("size", 1), backend=g["backend"],
                                  scheme=g["scheme"] if stage == "run" else "explicit")


def _child(cfg: dict, stage: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(cfg), stage], env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


# (configuration, stage): validation builds and checks the graph; a run adds state and records
SIZES = {
    "complete 800, validate": (_scenario(800, "complete"), "validate"),
    "complete 2000, validate": (_scenario(2000, "complete"), "validate"),
    "random_geometric 3000 r=0.4, validate": (_scenario(3000, "random_geometric", {"radius": 0.4}),
                                              "validate"),
}
SLOW_SIZES = {
    "random_geometric 3000 r=0.2, run": (_scenario(3000, "random_geometric", {"radius": 0.2}), "run"),
    "complete 4000, validate": (_scenario(4000, "complete"), "validate"),
    "erdos_renyi 2500 p=0.5, validate": (_scenario(2500, "erdos_renyi", {"p": 0.5}), "validate"),
    "barabasi_albert 30000 m=10, validate": (_scenario(30000, "barabasi_albert", {"m": 10}), "validate"),
    "watts_strogatz 10^5 k=20, validate": (_scenario(100_000, "watts_strogatz", {"k": 20}), "validate"),
    # explicit: the recording is what is measured (auto picks the implicit scheme here, whose
    # NumPy sweeps on a ring of 1,000 take many minutes)
    "ring 1000, 2000 records, run": (_scenario(1000, "ring", steps=2000, scheme="explicit"), "run"),
    "ring 10^5, run": (_scenario(100_000, "ring", steps=4), "run"),
    "ensemble 2000 x 4 followers, taichi run": (_scenario(4, "ring", steps=100, batch=2000,
                                                          backend="taichi"), "run"),
}


def _check_within_2x(cfg, stage):
    est = _estimate(cfg, stage)
    got = _child(cfg, stage)
    assert got["rc"] == "ok", got["rc"]
    peak = got["maxrss_kb"] * 1024
    ratio = est.total / peak
    assert 0.5 <= ratio <= 2.0, (f"estimate {memory.format_size(est.total)} ({est.describe()}) vs "
                                 f"measured peak {memory.format_size(peak)}: ratio {ratio:.2f}")


@pytest.mark.parametrize("name", list(SIZES), ids=list(SIZES))
def test_estimate_within_2x_of_the_measured_peak(name):
    _check_within_2x(*SIZES[name])


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SLOW_SIZES), ids=list(SLOW_SIZES))
def test_estimate_within_2x_of_the_measured_peak_larger(name):
    _check_within_2x(*SLOW_SIZES[name])


def test_over_limit_is_refused_before_allocation():
    # 2 * 10^8 edges (about 25 GB to build): refused with the default limit, in a small process
    cfg = _scenario(20_000, "complete")
    cfg["limits"] = {"max_memory": "4GiB"}
    got = _child(cfg, "refuse")
    assert got["rc"].startswith("ConfigError") and "topology.kind: this run needs about" in got["rc"]
    assert "limit is 4 GiB (limits.max_memory" in got["rc"]
    assert got["maxrss_kb"] * 1024 < 250 * 2**20  # the interpreter alone, nothing of M^2


def test_nothing_is_built_when_refused(monkeypatch):
    from ti_encircle import topology

    def boom(*a, **k):
        raise AssertionError("a graph was built although the estimate refused the run")

    monkeypatch.setattr(topology.families, "build_edges", boom)
    monkeypatch.setattr(topology.families, "square_factors", boom)
    for kind in ("complete", "grid", "ring", "erdos_renyi"):
        with pytest.raises(ConfigError, match="needs about"):
            load_config(_scenario(10**12, kind))


def test_estimated_edges_match_the_built_graphs():
    from ti_encircle.topology import build_edges, default_params

    cases = [(50, "ring", {}), (50, "path", {}), (50, "star", {}), (60, "complete", {}),
             (400, "grid", {}), (2000, "erdos_renyi", {}), (1500, "erdos_renyi", {"p": 0.05}),
             (3000, "random_geometric", {}), (2000, "random_geometric", {"radius": 0.3}),
             (2000, "watts_strogatz", {"k": 6}), (2000, "barabasi_albert", {"m": 3})]
    for m, kind, params in cases:
        e, _ = build_edges(kind, m, {**default_params(kind, m), **params})
        est = memory.estimate_edges(kind, m, params)
        assert 0.85 <= est / len(e) <= 1.15, (kind, m, params, est, len(e))


def test_estimate_is_a_float_for_absurd_sizes():
    est = memory.estimate_memory(2**63 - 1, "complete", n_steps=2**53, record_interval=1,
                                 batch=2**40)
    assert est.total > 1e40 and memory.format_size(est.total).endswith("GiB")


def test_parse_size_and_limits():
    assert memory.parse_size("16GiB") == 16 * 2**30
    assert memory.parse_size("500 MB") == 500 * 10**6
    assert memory.parse_size("2g") == 2 * 10**9
    assert memory.parse_size(1e9) == 10**9
    for bad in ("lots", "-1GB", "0", True, "1 parsec"):
        with pytest.raises(ValueError):
            memory.parse_size(bad)
    avail = memory.available_memory()
    assert avail is None or avail > 0
    with memory.limit_override(123):
        assert memory.memory_limit(456) == (123, "--max-memory")
    assert memory.memory_limit(456) == (456, "limits.max_memory")


def test_a_refusal_names_the_communication_part_when_it_dominates():
    """A delay ring of 10^5 steps (about 9 GiB) is what to shorten; the message says so."""
    cfg = _scenario(1000, "ring", steps=200_000, rec=1000)
    cfg["communication"] = {"delay": 10.0}
    cfg["limits"] = {"max_memory": "4GiB"}
    with pytest.raises(ConfigError) as info:
        load_config(cfg)
    (msg,) = info.value.errors
    assert msg.startswith("communication.delay: this run needs about"), msg
    assert "mostly the communication arrays" in msg and "a shorter communication.delay" in msg

