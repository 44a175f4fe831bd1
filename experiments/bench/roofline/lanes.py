"""Would hand-written SIMD lanes help? The observer update (9), (16) of a ring, one agent per
iteration against eight agents per iteration as the lanes of a ``ti.Vector`` (issue 18, item 2).

Run from the repository root: ``python experiments/bench/roofline/lanes.py --threads T [--m M]``.
Both kernels compute, for every follower i of a ring stored struct-of-arrays (12 observer
columns, each a contiguous (M + 2,) array with one ghost entry at each end), the 12 new observer
values of one explicit step: the neighbour sum z = 2 o_i - o_{i-1} - o_{i+1} + a_i0 (o_i - ref),
then o_i + h (drift - g z |z| - beta sign z) with the engine's drift (phi_v, phi_a, -r phi_a): the
engine's observer arithmetic for a ring, without its CSR gather. The lanes version computes the
same numbers (checked bit for bit) for agents i .. i + 7 at once. Prints ms per launch (median of
7, alternating) and the ratio.
"""

import argparse
import os
import statistics
import time

import numpy as np
import taichi as ti

from ti_encircle.backends.taichi.engine import ensure_taichi

LANES = 8
BLOCK = 512
any_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
any_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)


@ti.func
def sgn(x):
    return ti.select(x > 0.0, 1.0, ti.select(x < 0.0, -1.0, 0.0))


@ti.func
def drift_of(o: ti.template(), col: ti.template(), i, r):
    d = 0.0
    if ti.static((col % 6) // 2 < 2):
        d = o[col + 2, i]
    else:
        d = -r * o[col, i]
    return d


@ti.kernel
def k_scalar(o: any_2, out: any_2, ref: any_1, g: any_2, a0: any_1, h: ti.f64, r: ti.f64):
    m = o.shape[1] - 2
    ti.loop_config(block_dim=1)
    for blk in range((m + BLOCK - 1) // BLOCK):
        for i in range(1 + blk * BLOCK, 1 + ti.min(m, (blk + 1) * BLOCK)):
            for col in ti.static(range(12)):
                x = o[col, i]
                z = 2.0 * x - o[col, i - 1] - o[col, i + 1] + a0[i] * (x - ref[col])
                out[col, i] = x + h * (drift_of(o, col, i, r) - g[col // 2, i] * z * ti.abs(z) - g[6 + col // 2, i] * sgn(z))


@ti.kernel
def k_lanes(o: any_2, out: any_2, ref: any_1, g: any_2, a0: any_1, h: ti.f64, r: ti.f64):
    """M must be a multiple of 8 (so is every block)."""
    m = o.shape[1] - 2
    ti.loop_config(block_dim=1)
    for blk in range((m + BLOCK - 1) // BLOCK):
        for q in range((ti.min(m, (blk + 1) * BLOCK) - blk * BLOCK) // LANES):
            i = 1 + blk * BLOCK + q * LANES
            pin = ti.Vector([a0[i + k] for k in ti.static(range(LANES))])
            for col in ti.static(range(12)):
                x = ti.Vector([o[col, i + k] for k in ti.static(range(LANES))])
                lo = ti.Vector([o[col, i + k - 1] for k in ti.static(range(LANES))])
                hi = ti.Vector([o[col, i + k + 1] for k in ti.static(range(LANES))])
                gs = ti.Vector([g[col // 2, i + k] for k in ti.static(range(LANES))])
                gb = ti.Vector([g[6 + col // 2, i + k] for k in ti.static(range(LANES))])
                d = ti.Vector.zero(ti.f64, LANES)
                if ti.static((col % 6) // 2 < 2):
                    d = ti.Vector([o[col + 2, i + k] for k in ti.static(range(LANES))])
                else:
                    d = -r * x
                z = 2.0 * x - lo - hi + pin * (x - ref[col])
                s = ti.select(z > 0.0, 1.0, ti.select(z < 0.0, -1.0, 0.0))
                new = x + h * (d - gs * z * ti.abs(z) - gb * s)
                for k in ti.static(range(LANES)):
                    out[col, i + k] = new[k]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, required=True)
    ap.add_argument("--m", type=int, default=1_000_000)
    args = ap.parse_args()
    # (with ti.init(..., real_matrix_scalarize=False), which would hand the vectors to LLVM as
    # vector types, Taichi 1.7.4 aborted compiling k_lanes: "terminate called after throwing an
    # instance of 'std::string'")
    ensure_taichi(threads=args.threads)
    m = args.m - args.m % LANES
    rng = np.random.default_rng(0)
    o = rng.normal(size=(20, m + 2))
    g = rng.uniform(0.5, 2.0, size=(12, m + 2))
    a0 = np.zeros(m + 2)
    a0[1::40] = 1.0
    ref = rng.normal(size=12)
    outs = {"scalar": np.zeros_like(o), "lanes": np.zeros_like(o)}
    kern = {"scalar": k_scalar, "lanes": k_lanes}
    for name in kern:
        kern[name](o, outs[name], ref, g, a0, 1e-4, 5.6956)
    same = bool(np.array_equal(outs["scalar"], outs["lanes"]))
    logs = {name: [] for name in kern}
    for _ in range(7):
        for name, k in kern.items():
            ti.sync()
            t0 = time.perf_counter()
            k(o, outs[name], ref, g, a0, 1e-4, 5.6956)
            ti.sync()
            logs[name].append(time.perf_counter() - t0)
    med = {name: statistics.median(v) for name, v in logs.items()}
    print(f"M={m} threads={args.threads} load {os.getloadavg()[0]:.2f} bit-identical {same}: "
          + ", ".join(f"{n} {t * 1e3:.2f} ms ({t / m * 1e9:.1f} ns/agent)" for n, t in med.items())
          + f"; scalar/lanes {med['scalar'] / med['lanes']:.2f}x")


if __name__ == "__main__":
    main()
