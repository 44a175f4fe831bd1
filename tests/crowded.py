"""The crowded start of issue #11 (60 followers in a 3 m box, leader and target inside): shared by
the collision tests."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from ti_encircle.config import load_config, read_yaml
from ti_encircle.problem import build_problem
from ti_encircle.topology import build_topology

#: the collision statistics of the backend contract, as the tests compare them
COLL_KEYS = ("collision_min_distance", "collision_pair_i", "collision_pair_j", "collision_min_step",
             "collision_steps", "collision_max_pairs", "collision_first_step")


@pytest.fixture(scope="module")
def engine_cls():
    """The Taichi engine class (imported inside the test session)."""
    from ti_encircle.engine import Engine

    return Engine


def problem_of(raw):
    """(config, problem) of a scenario mapping."""
    cfg = load_config(raw)
    return cfg, build_problem(cfg, build_topology(cfg))


#: the safety section of the crowded start's collision-free run (slots 0.8 m apart)
AVOIDING = {"radius": 0.5, "gain": 20.0, "damping": 60.0}
#: the same with the issue's slots 0.4 m apart (4 vehicle radii): a smaller d_s, a stronger push
AVOIDING_04 = {"radius": 0.35, "gain": 40.0, "damping": 100.0}


def crowded_raw(safety: bool, t_final: float = 8.0, scheme: str = "implicit", count: int = 60,
                spacing: float = 0.4, **extra) -> dict:
    """The scenario mapping: 8 x 8 lattice points 0.4 m apart in [-1.4, 1.4]^2, jittered by at
    most 0.05 m (seeded): the leader on one, 60 followers on 60 others, the target at the centre
    (0.28 m from the nearest points); every pair starts at least 0.3 m apart (no collision at
    t = 0, vehicle.radius 0.1 m). Ring: slots ``spacing`` apart (0.4 m: l = 61 x 0.4 / 2 pi = 3.88 m;
    :data:`AVOIDING` reaches the ring without a collision at 0.8 m)."""
    rng = np.random.default_rng(11)
    g = -1.4 + 0.4 * np.arange(8)
    pts = np.array([[x, y] for y in g for x in g]) + rng.uniform(-0.05, 0.05, size=(64, 2))
    order = rng.permutation(64)
    raw = copy.deepcopy(read_yaml("configs/paper.yaml"))
    raw["target"] = {"p0": [0.0, 0.0], "v0": [0.0, 0.0], "a0": [0.0, 0.0]}
    raw["leader"] = {"p0": pts[order[0]].tolist()}
    raw["followers"] = {"count": count, "p0": pts[order[1:count + 1]].tolist()}
    raw["topology"] = {"kind": "ring", "pinned": [1]}
    raw["controller"]["l"] = {"slot_spacing": spacing}
    raw["integration"].update(scheme=scheme, t_final=t_final, record_interval=50)
    raw["vehicle"] = {"radius": 0.1}
    if safety:
        raw["safety"] = {"radius": 0.3, "gain": 2.0}
    raw.pop("output", None)
    raw.update(extra)
    return raw


def crowded(safety: bool, **kw):
    return load_config(crowded_raw(safety, **kw))
