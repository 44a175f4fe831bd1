"""The memory plan counts the proximity grid's buffers (issue #11): ``grid_bytes`` covers what
the Taichi engine allocates for the grid, and ``estimate_memory`` adds it only with proximity."""

from __future__ import annotations

import numpy as np
import pytest

from ti_encircle.problem.memory import estimate_memory, grid_bytes


@pytest.mark.parametrize("n, batch", [(1, 1), (5, 1), (1001, 1), (100001, 1), (300, 4)])
def test_grid_bytes_covers_the_allocated_buffers(n, batch):
    from ti_encircle.features.proximity.grid import allocate_lists, allocate_workspace

    ws = {**allocate_workspace(batch, n), **allocate_lists(batch, n)}
    copy = np.zeros((batch, 4)).nbytes  # the fused kernels' target copy (positions: ws["spos"])
    allocated = sum(a.nbytes for a in ws.values()) + copy
    assert allocated <= grid_bytes(n, batch) <= 1.1 * allocated + 256


def test_estimate_counts_the_grid_only_with_proximity():
    kw = dict(n_steps=1000, record_interval=10, batch=2)
    off = estimate_memory(10**5, "ring", **kw)
    on = estimate_memory(10**5, "ring", proximity=True, **kw)
    assert "proximity" not in off.parts
    assert on.parts["proximity"] == grid_bytes(10**5 + 1, 2)
    assert on.total == pytest.approx(off.total + grid_bytes(10**5 + 1, 2))


def test_validation_plans_the_grid_where_a_section_turns_it_on(monkeypatch):
    from ti_encircle.config import checks, load_config

    seen = []
    import ti_encircle.problem.memory as mem

    real = mem.estimate_memory
    monkeypatch.setattr(mem, "estimate_memory", lambda *a, **k: seen.append(k) or real(*a, **k))
    load_config("configs/paper.yaml")
    load_config("configs/paper.yaml", ["vehicle.radius=0.1"])
    assert [k.get("proximity") for k in seen] == [False, True]
    assert checks  # the check lives there
