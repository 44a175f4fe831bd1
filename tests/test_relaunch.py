"""Relaunching a kernel with its arguments bound once (backends/taichi/relaunch.py) does what the
ordinary calls do, and falls back to them for a kernel that returns a value."""

import numpy as np


def test_a_relaunch_does_what_the_calls_do():
    from ti_encircle.backends.taichi.engine import ensure_taichi
    from ti_encircle.backends.taichi.relaunch import Relaunch

    ensure_taichi()
    import taichi as ti

    arr = ti.types.ndarray(dtype=ti.f64, ndim=1)

    @ti.kernel
    def step(x: arr, y: arr, c: arr):
        for i in range(x.shape[0]):
            y[i] = 0.5 * x[i] + c[0] * ti.sin(x[i])

    x0 = np.linspace(0.0, 3.0, 1000)
    a, b, c = x0.copy(), np.zeros_like(x0), np.array([0.25])
    runs = {0: Relaunch(step, (a, b, c)), 1: Relaunch(step, (b, a, c))}
    for k in range(50):
        c[0] = 0.25 + 0.01 * k  # values inside a bound array change between launches
        runs[k % 2]()
    ref_a, ref_b = x0.copy(), np.zeros_like(x0)
    for k in range(50):
        c[0] = 0.25 + 0.01 * k
        if k % 2 == 0:
            step(ref_a, ref_b, c)
        else:
            step(ref_b, ref_a, c)
    ti.sync()
    np.testing.assert_array_equal(a, ref_a)
    np.testing.assert_array_equal(b, ref_b)
    assert runs[0]._handle is not None  # bound, not called the ordinary way

    @ti.kernel
    def total(x: arr) -> ti.f64:
        s = 0.0
        for i in range(x.shape[0]):
            s += x[i]
        return s

    r = Relaunch(total, (a,))
    r()
    r()
    assert r._handle is None  # a kernel that returns syncs: ordinary calls
