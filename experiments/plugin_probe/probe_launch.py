"""Launch cost of one kernel with its arrays as positional arguments against the same in argpacks.

Every kernel has the same trivial body (one element of the first array incremented, so that the
launch, not the work, is timed) and takes NumPy arrays (what the engine passes today). Variants,
each with 10 and with 40 one-dimensional f64 arrays:

* ``positional``: ``k(a0, ..., a{n-1})``, as ``kernel_step`` takes them today;
* ``positional+dummy``: the n positional arrays and a pack of one unused i32 (what a step
  without features would take if the feature pack were always in the signature);
* ``positional+feat10``: n - 10 positional arrays and the last 10 in one root pack holding one
  nested feature pack (the proposed signature: core positional, features packed);
* ``one-pack``: ``k(p)`` with one argpack of n ndarray members, the pack built once;
* ``packs-of-10``: ``k(p0, ..., p{n/10-1})``, one pack per (pretend) feature of 10 members
  (member names distinct across the packs: Taichi 1.7.4 needs that, see ``probe_argpack.py``);
* ``nested``: ``k(p)`` with p an argpack of argpacks of 10 members;
* ``one-pack+swap``: the one pack, with two members reassigned before every launch (what the
  per-step launch's double buffer swap would cost if src/dst were pack members);
* ``one-pack+rebuild``: a new pack built before every launch;
* ``positional-ti``, ``one-pack-ti``: ``ti.ndarray`` arguments instead of NumPy arrays.

The time is the median over ``--repeats`` repeats (default 9) of the mean over ``--launches``
launches (default 300), variants interleaved in each repeat so that load drifts hit all of
them alike; beside the wall time, the process's CPU time per launch (``time.process_time``,
with Taichi held to one thread), which a loaded machine disturbs less since a launch is
single-threaded Python and C++ work. ``uptime`` is printed before and after (the machine is
shared). Run from the
repository root::

    python experiments/plugin_probe/probe_launch.py > experiments/plugin_probe/probe_launch.txt
"""

import argparse
import importlib.util
import os
import platform
import statistics
import subprocess
import tempfile
import time

import numpy as np
import taichi as ti

f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)


def load_kernels(n):
    """Kernels for n arrays, written to a module file (``ti.kernel`` reads the source)."""
    packs = n // 10
    names = [f"a{j}" for j in range(n)]
    lines = ["import taichi as ti", ""]
    body = "    for i in range(1):\n        {first}[0] += 1.0\n"
    lines.append("def k_positional(" + ", ".join(f"{x}: f64_1" for x in names) + "):")
    lines.append(body.format(first="a0"))
    lines.append("def k_one_pack(p: P_ALL):")
    lines.append(body.format(first="p.a0"))
    lines.append("def k_packs_of_10(" + ", ".join(f"p{j}: P10_{j}" for j in range(packs)) + "):")
    lines.append(body.format(first="p0.f0_a0"))
    lines.append("def k_positional_dummy(" + ", ".join(f"{x}: f64_1" for x in names) + ", d: P_DUMMY):")
    lines.append(body.format(first="a0"))
    lines.append("def k_positional_feat(" + ", ".join([f"{x}: f64_1" for x in names[:n - 10]]
                                                      + ["f: P_FEAT"]) + "):")
    lines.append(body.format(first="a0" if n > 10 else "f.feature.a0"))
    lines.append("def k_nested(p: P_NEST):")
    lines.append(body.format(first="p.f0.a0"))
    src = "\n".join(lines)
    d = tempfile.mkdtemp(prefix="probe_launch_")
    path = os.path.join(d, f"launch_{n}.py")
    with open(path, "w") as fh:
        fh.write(src)
    spec = importlib.util.spec_from_file_location(f"launch_{n}", path)
    mod = importlib.util.module_from_spec(spec)
    mod.f64_1 = f64_1
    mod.P_ALL = ti.types.argpack(**{x: f64_1 for x in names})
    mod.P10 = ti.types.argpack(**{f"a{j}": f64_1 for j in range(10)})
    # top-level packs need distinct member names (Taichi 1.7.4, see probe_argpack.py)
    for q in range(packs):
        setattr(mod, f"P10_{q}", ti.types.argpack(**{f"f{q}_a{j}": f64_1 for j in range(10)}))
    mod.P_NEST = ti.types.argpack(**{f"f{j}": mod.P10 for j in range(packs)})
    mod.P_DUMMY = ti.types.argpack(none=ti.i32)  # Taichi 1.7.4 cannot make an empty pack type
    mod.P_FEAT = ti.types.argpack(feature=mod.P10)
    spec.loader.exec_module(mod)
    return mod, {k: ti.kernel(getattr(mod, k)) for k in
                 ("k_positional", "k_one_pack", "k_packs_of_10", "k_nested",
                  "k_positional_dummy", "k_positional_feat")}


def variants(n):
    mod, k = load_kernels(n)
    arrs = [np.zeros(4) for _ in range(n)]
    spare = [np.zeros(4), np.zeros(4)]
    names = [f"a{j}" for j in range(n)]
    one = mod.P_ALL(**dict(zip(names, arrs)))
    p10 = [getattr(mod, f"P10_{q}")(**{f"f{q}_a{j}": arrs[10 * q + j] for j in range(10)})
           for q in range(n // 10)]
    inner = [mod.P10(**{f"a{j}": arrs[10 * q + j] for j in range(10)}) for q in range(n // 10)]
    nest = mod.P_NEST(**{f"f{q}": inner[q] for q in range(n // 10)})
    dummy = mod.P_DUMMY(none=0)
    feat = mod.P_FEAT(feature=mod.P10(**{f"a{j}": arrs[n - 10 + j] for j in range(10)}))
    tarrs = [ti.ndarray(ti.f64, 4) for _ in range(n)]
    tone = mod.P_ALL(**dict(zip(names, tarrs)))
    state = {"par": 0}

    def swap():
        par = state["par"]
        one.a1, one.a2 = (spare[0], spare[1]) if par == 0 else (arrs[1], arrs[2])
        state["par"] = 1 - par
        k["k_one_pack"](one)

    def rebuild():
        k["k_one_pack"](mod.P_ALL(**dict(zip(names, arrs))))

    return {
        "positional": lambda: k["k_positional"](*arrs),
        "positional+dummy": lambda: k["k_positional_dummy"](*arrs, dummy),
        "positional+feat10": lambda: k["k_positional_feat"](*arrs[:n - 10], feat),
        "one-pack": lambda: k["k_one_pack"](one),
        "packs-of-10": lambda: k["k_packs_of_10"](*p10),
        "nested": lambda: k["k_nested"](nest),
        "one-pack+swap": swap,
        "one-pack+rebuild": rebuild,
        "positional-ti": lambda: k["k_positional"](*tarrs),
        "one-pack-ti": lambda: k["k_one_pack"](tone),
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--launches", type=int, default=300)
    args = ap.parse_args()
    print("uptime before:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    ti.init(arch=ti.cpu, default_fp=ti.f64, offline_cache=False, log_level=ti.ERROR,
            cpu_max_num_threads=1)
    print(f"taichi {ti.__version__}, python {platform.python_version()}, {platform.machine()}, "
          f"repeats {args.repeats} x {args.launches} launches, median of the per-repeat means")
    for n in (10, 40):
        v = variants(n)
        for fn in v.values():  # compile and warm every variant first
            for _ in range(50):
                fn()
        ti.sync()
        times = {name: [] for name in v}
        cpu = {name: [] for name in v}
        for _ in range(args.repeats):
            for name, fn in v.items():
                c0 = time.process_time()
                t0 = time.perf_counter()
                for _ in range(args.launches):
                    fn()
                times[name].append((time.perf_counter() - t0) / args.launches)
                cpu[name].append((time.process_time() - c0) / args.launches)
        base = statistics.median(times["positional"])
        cbase = statistics.median(cpu["positional"])
        for name, ts in times.items():
            med = statistics.median(ts)
            cmed = statistics.median(cpu[name])
            print(f"n={n:2d} {name:18s} wall {med * 1e6:7.1f} us (x{med / base:4.2f}; min {min(ts) * 1e6:6.1f})"
                  f"   cpu {cmed * 1e6:7.1f} us (x{cmed / cbase:4.2f}; min {min(cpu[name]) * 1e6:6.1f})")
    print("uptime after: ", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
