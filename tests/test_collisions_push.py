"""The per-step launch's lean kernel for runs whose only feature is proximity (issue #11,
``backends/taichi/step_push.py``): it is the one such runs take, and its results are bit for bit
those of the full instance of ``kernel_step`` (and of the fused loop), with the push, its
damping and the held integral on; a run with another feature keeps the full instance."""

from __future__ import annotations

import numpy as np

from crowded import COLL_KEYS, crowded_raw, engine_cls, problem_of  # noqa: F401


def test_push_kernel_equals_the_full_instance(engine_cls, monkeypatch):
    from ti_encircle.backends.taichi import schemes
    from ti_encircle.backends.taichi.step_push import launch_step_push

    raw = crowded_raw(True, t_final=0.4, scheme="explicit", count=30)
    raw["safety"] = {"radius": 0.38, "gain": 20.0, "damping": 60.0}
    _, pb = problem_of(raw)
    buf = schemes.SCHEMES["explicit"].buffers(pb, np.float64)
    assert schemes.SCHEMES["explicit"].step_kernel(buf) is launch_step_push
    lean = engine_cls(launch="per_step").run_raw(pb)
    fused = engine_cls(launch="fused_loop").run_raw(pb)
    monkeypatch.setattr(schemes, "uses_push_kernel", lambda buf: False)
    assert schemes.SCHEMES["explicit"].step_kernel(buf) is not launch_step_push
    full = engine_cls(launch="per_step").run_raw(pb)
    assert lean.stats_dict(0)["collision_min_distance"] < 0.38  # pairs within d_s: pushed
    for other in (full, fused):
        for name in lean.ARRAYS:
            np.testing.assert_array_equal(getattr(lean, name), getattr(other, name), err_msg=name)
        assert lean.stats == other.stats
        for key in COLL_KEYS:
            assert lean.stats_dict(0)[key] == other.stats_dict(0)[key], key


def test_another_feature_keeps_the_full_instance():
    from ti_encircle.backends.taichi import schemes

    raw = crowded_raw(True, t_final=0.1, scheme="explicit", count=5)
    raw["controller"]["omega"] = 0.1  # a rotating ring: a feature the lean kernel leaves out
    _, pb = problem_of(raw)
    buf = schemes.SCHEMES["explicit"].buffers(pb, np.float64)
    assert not schemes.uses_push_kernel(buf)
    assert schemes.SCHEMES["explicit"].variant(buf) == "full"


def test_auto_launch_takes_the_per_step_launch_for_a_large_proximity_run(monkeypatch):
    from ti_encircle.backends.taichi import step_push
    from ti_encircle.backends.taichi.engine import choose_launch

    monkeypatch.setattr(step_push, "PROXIMITY_PER_STEP_MIN_AGENTS", 31)  # stands in for 5e4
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
