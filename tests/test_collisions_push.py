"""The per-step launch of runs whose only feature is proximity (issue #11): the registry gives
them their own instance (the push and the held integral, no other feature's code), compiled with
Taichi's control-flow-graph optimisation, and its results are bit for bit those of the fused loop;
a run with another feature has both in its instance, compiled without the optimisation."""

from __future__ import annotations

import contextlib

import numpy as np

from crowded import COLL_KEYS, crowded_raw, engine_cls, problem_of  # noqa: F401


def test_proximity_per_step_instance_equals_the_fused_loop(engine_cls):
    from ti_encircle.backends.taichi import schemes

    raw = crowded_raw(True, t_final=0.4, scheme="explicit", count=30)
    raw["safety"] = {"radius": 0.38, "gain": 20.0, "damping": 60.0}
    _, pb = problem_of(raw)
    ex = schemes.SCHEMES["explicit"]
    buf = ex.buffers(pb, np.float64, "per_step")
    assert ex.variant(buf) == "proximity"
    assert isinstance(ex.compile_settings(buf), contextlib.nullcontext)  # the optimisation on
    lean = engine_cls(launch="per_step").run_raw(pb)
    fused = engine_cls(launch="fused_loop").run_raw(pb)
    assert lean.stats_dict(0)["collision_min_distance"] < 0.38  # pairs within d_s: pushed
    for name in lean.ARRAYS:
        np.testing.assert_array_equal(getattr(lean, name), getattr(fused, name), err_msg=name)
    assert lean.stats == fused.stats
    for key in COLL_KEYS:
        assert lean.stats_dict(0)[key] == fused.stats_dict(0)[key], key


def test_another_feature_joins_the_instance():
    from ti_encircle.backends.taichi import schemes

    raw = crowded_raw(True, t_final=0.1, scheme="explicit", count=5)
    raw["controller"]["omega"] = 0.1  # a rotating ring
    _, pb = problem_of(raw)
    ex = schemes.SCHEMES["explicit"]
    buf = ex.buffers(pb, np.float64, "per_step")
    assert ex.variant(buf) == "proximity+rotation"
    assert not isinstance(ex.compile_settings(buf), contextlib.nullcontext)


def test_auto_launch_takes_the_per_step_launch_for_a_large_proximity_run(monkeypatch):
    from ti_encircle.backends.taichi.engine import choose_launch
    from ti_encircle.features.proximity import feature

    monkeypatch.setattr(feature, "PROXIMITY_PER_STEP_MIN_AGENTS", 31)  # stands in for 5e4
    _, small = problem_of(crowded_raw(True, t_final=0.1, scheme="explicit", count=20))
    _, pb = problem_of(crowded_raw(True, t_final=0.1, scheme="explicit", count=30))
    _, off = problem_of({**crowded_raw(False, t_final=0.1, scheme="explicit", count=30),
                         "vehicle": None})
    rot = crowded_raw(True, t_final=0.1, scheme="explicit", count=30)
    rot["controller"]["omega"] = 0.1
    _, rot = problem_of(rot)
    assert choose_launch(pb) == "per_step"
    assert choose_launch(pb, "fused_loop") == "fused_loop"
    assert choose_launch(small) == choose_launch(off) == choose_launch(rot) == "fused_loop"
    _, imp = problem_of(crowded_raw(True, t_final=0.1, scheme="implicit", count=30))
    assert choose_launch(imp) == "fused_loop"  # the implicit scheme has the fused loop only


def test_the_grid_skin_and_the_lists_change_no_number(engine_cls, monkeypatch):
    """The grid and its lists are reused between steps while they hold (``SKIN_FRACTION``): a
    run equals, bit for bit, the same run with no skin (a build at every step) and the same run
    whose lists start too small (queried over the cells until they are grown), in both launches
    and in the implicit scheme."""
    from ti_encircle.features.proximity import grid as proximity

    variants = {"default": (proximity.SKIN_FRACTION, proximity.LIST_ENTRIES_PER_AGENT),
                "no skin": (0.0, proximity.LIST_ENTRIES_PER_AGENT),
                "small lists": (proximity.SKIN_FRACTION, 1)}
    runs = {}
    for name, (skin, entries) in variants.items():
        monkeypatch.setattr(proximity, "SKIN_FRACTION", skin)
        monkeypatch.setattr(proximity, "LIST_ENTRIES_PER_AGENT", entries)
        for scheme, launch in (("explicit", "per_step"), ("explicit", "fused_loop"),
                               ("implicit", "fused_loop")):
            raw = crowded_raw(True, t_final=0.4, scheme=scheme, count=30)
            raw["safety"] = {"radius": 0.38, "gain": 20.0, "damping": 60.0}
            _, pb = problem_of(raw)
            runs[name, scheme, launch] = engine_cls(launch=launch).run_raw(pb)
    for (name, scheme, launch), run in runs.items():
        base = runs["default", scheme, launch]
        assert run.stats_dict(0)["collision_min_distance"] < 0.38  # pairs within d_s: pushed
        for array in run.ARRAYS:
            np.testing.assert_array_equal(getattr(run, array), getattr(base, array),
                                          err_msg=f"{name} {scheme} {launch} {array}")
        assert run.stats == base.stats
