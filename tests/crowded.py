"""The crowded start of issue #11 (60 followers in a 3 m box, leader and target inside): shared by
the collision tests."""

from __future__ import annotations

import pytest

from ti_encircle.config import load_config
from ti_encircle.problem.build import build_problem
from ti_encircle.config.scenarios import crowded_start
from ti_encircle.topology import build_topology

#: the collision statistics of the backend contract, as the tests compare them
COLL_KEYS = ("collision_min_distance", "collision_pair_i", "collision_pair_j", "collision_min_step",
             "collision_steps", "collision_max_pairs", "collision_first_step")


@pytest.fixture(scope="module")
def engine_cls():
    """The Taichi engine class (imported inside the test session)."""
    from ti_encircle.backends.taichi.engine import Engine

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
    """:func:`ti_encircle.config.scenarios.crowded_start` with the tests' weak push (``safety``: d_s
    0.3 m, gain 2) or none, and ``extra`` top-level sections. :data:`AVOIDING` reaches the ring
    without a collision at 0.8 m slots, :data:`AVOIDING_04` at 0.4 m."""
    raw = crowded_start(count, spacing, t_final, scheme,
                        {"radius": 0.3, "gain": 2.0} if safety else None)
    raw.update(extra)
    return raw


def crowded(safety: bool, **kw):
    return load_config(crowded_raw(safety, **kw))
