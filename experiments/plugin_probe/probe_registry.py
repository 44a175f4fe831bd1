"""Three ways to write one step with optional features, compiled and compared.

A small model of the engine's fused kernel (parallel over members, each member's time loop
serial, a loop over agents with a neighbour exchange, an observer residual and a control law)
with three optional features, each owning arrays and scalar parameters:

* ``prox``: a push added to the control (hook ``control``), gain ``k``, array ``acc`` (B, N, 2);
* ``comm``: neighbours' messages read from a held copy (hook ``message``), array ``held``
  (B, N, 2), scalar ``mix``;
* ``noise``: a bounded disturbance on the acceleration (hook ``control``), array ``w`` (B, N, 2),
  bound ``d``.

Variants (``--variant``):

* ``positional``: today's style. One kernel, every array a positional argument (features' arrays
  as placeholders when off), a ``full: ti.template()`` flag compiling all features in or out,
  run-time switches in a float array.
* ``registry``: the proposed style. ``build_step(features)`` makes a kernel from a closure over a
  tuple of feature objects; the kernel takes a core argpack and one root argpack of one nested
  argpack per *active* feature; each hook point is ``for f in ti.static(FEATS): f.hook(...)``,
  so an inactive feature is not in the code at all. One compiled instance per active set.
* ``static-flags``: the registry's hooks, but one hand-written kernel with one
  ``ti.template()`` flag per feature (``ti.static(if)``), all arrays in argpacks.

Each run prints the first launch's wall time (the compile, or the offline cache's load), the
offline cache's size and a checksum of the result, and whether the second process found the
kernel in the cache (``hit``: no kernel file added or rewritten); ``--driver`` runs every variant and feature set
in child processes, each twice on one fresh cache folder (the second run is the cache's hit), and
checks that the three variants give identical arrays::

    python experiments/plugin_probe/probe_registry.py --driver > experiments/plugin_probe/probe_registry.txt
    PROBE_FAST_MATH=1 python experiments/plugin_probe/probe_registry.py --driver \
        > experiments/plugin_probe/probe_registry_fast_math.txt
"""

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

B, N, K = 4, 16, 200  # members, agents, steps per launch
#: unrolled terms of the control law (``--unroll``): makes the kernel big enough that a fresh
#: compile takes seconds, as the engine's do
UNROLL = int(os.environ.get("PROBE_UNROLL", "150"))
#: ``fast_math`` (``PROBE_FAST_MATH=1``): the engine runs with it off (``engine.ensure_taichi``);
#: on, LLVM may contract and reassociate differently in differently shaped code
FAST_MATH = os.environ.get("PROBE_FAST_MATH", "0") == "1"


# ---------------------------------------------------------------- the model (taichi-free setup)
def host_arrays():
    rng = np.random.default_rng(7)
    return dict(
        state=rng.normal(size=(B, N, 4)),
        params=np.abs(rng.normal(size=(N, 3))) + 0.5,
        nbr=np.roll(np.arange(N, dtype=np.int32), 1),
        acc=rng.normal(size=(B, N, 2)) * 0.1,
        held=rng.normal(size=(B, N, 2)),
        w=rng.uniform(-1.0, 1.0, size=(B, N, 2)),
    )


SCAL = dict(h=1e-3, k_prox=0.7, mix=0.25, d=0.05)


def run_variant(variant, active):
    import taichi as ti

    ti.init(arch=ti.cpu, default_fp=ti.f64, log_level=ti.ERROR, fast_math=FAST_MATH,
            offline_cache=True, offline_cache_file_path=os.environ["PROBE_CACHE"])
    f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
    f64_3 = ti.types.ndarray(dtype=ti.f64, ndim=3)
    i32_1 = ti.types.ndarray(dtype=ti.i32, ndim=1)

    # ------------------------------------------------------------------- the features' hooks
    @ti.func
    def core_message(state: ti.template(), b, j):
        return ti.Vector([state[b, j, 0], state[b, j, 1]])

    @ti.func
    def comm_message(fp: ti.template(), msg, b, j):
        return (1.0 - fp.mix) * msg + fp.mix * ti.Vector([fp.held[b, j, 0], fp.held[b, j, 1]])

    @ti.func
    def prox_control(fp: ti.template(), u, b, i):
        return u + fp.k * ti.Vector([fp.acc[b, i, 0], fp.acc[b, i, 1]])

    @ti.func
    def noise_control(fp: ti.template(), u, b, i):
        return u + fp.d * ti.Vector([fp.w[b, i, 0], fp.w[b, i, 1]])

    @ti.func
    def identity_message(fp: ti.template(), msg, b, j):
        return msg

    @ti.func
    def identity_control(fp: ti.template(), u, b, i):
        return u

    class Feature:
        """A registry entry: its pack type, how to fill it, its hooks (no-ops by default)."""
        message = identity_message
        control = identity_control

    class Prox(Feature):
        name = "prox"
        pack = ti.types.argpack(acc=f64_3, k=ti.f64)
        control = prox_control

        @staticmethod
        def fill(a):
            return Prox.pack(acc=a["acc"], k=SCAL["k_prox"])

    class Comm(Feature):
        name = "comm"
        pack = ti.types.argpack(held=f64_3, mix=ti.f64)
        message = comm_message

        @staticmethod
        def fill(a):
            return Comm.pack(held=a["held"], mix=SCAL["mix"])

    class Noise(Feature):
        name = "noise"
        pack = ti.types.argpack(w=f64_3, d=ti.f64)
        control = noise_control

        @staticmethod
        def fill(a):
            return Noise.pack(w=a["w"], d=SCAL["d"])

    REGISTRY = (Prox, Comm, Noise)

    def member(pack, name):
        """``pack.<name>`` at compile time (a Python call Taichi need not warn about)."""
        return getattr(pack, name)

    member._is_taichi_function = False
    Core = ti.types.argpack(state=f64_3, params=f64_2, nbr=i32_1, h=ti.f64)

    @ti.func
    def law_terms(u, x, v, p):
        for r in ti.static(range(UNROLL)):  # a stand-in for a long control law
            u = u + (1e-3 / (r + 1)) * ti.sin(p * x + ti.cast(r, ti.f64) * v)
        return u

    @ti.func
    def core_step(core: ti.template(), b, i, msg, u_extra):
        x = ti.Vector([core.state[b, i, 0], core.state[b, i, 1]])
        v = ti.Vector([core.state[b, i, 2], core.state[b, i, 3]])
        resid = msg - x  # the observer residual (a stand-in for (9))
        u = -core.params[i, 0] * (x - msg) - core.params[i, 1] * v + core.params[i, 2] * ti.tanh(resid)
        u = law_terms(u, x, v, core.params[i, 2])
        u = u + u_extra
        return x + core.h * v, v + core.h * u

    a = host_arrays()
    t0 = time.perf_counter()
    if variant == "registry":
        feats = tuple(f for f in REGISTRY if f.name in active)
        root_type = ti.types.argpack(**{f.name: f.pack for f in feats}) if feats else None

        def build_step(FEATS, Root):
            if Root is None:
                @ti.kernel
                def step(core: Core):
                    for b in range(core.state.shape[0]):
                        for _k in range(K):
                            for i in range(core.state.shape[1]):
                                j = core.nbr[i]
                                msg = core_message(core.state, b, j)
                                x, v = core_step(core, b, i, msg, ti.Vector([0.0, 0.0]))
                                core.state[b, i, 0] = x[0]
                                core.state[b, i, 1] = x[1]
                                core.state[b, i, 2] = v[0]
                                core.state[b, i, 3] = v[1]
                return step

            @ti.kernel
            def step_f(core: Core, fp: Root):
                for b in range(core.state.shape[0]):
                    for _k in range(K):
                        for i in range(core.state.shape[1]):
                            j = core.nbr[i]
                            msg = core_message(core.state, b, j)
                            for f in ti.static(FEATS):
                                msg = f.message(member(fp, f.name), msg, b, j)
                            u = ti.Vector([0.0, 0.0])
                            for f in ti.static(FEATS):
                                u = f.control(member(fp, f.name), u, b, i)
                            x, v = core_step(core, b, i, msg, u)
                            core.state[b, i, 0] = x[0]
                            core.state[b, i, 1] = x[1]
                            core.state[b, i, 2] = v[0]
                            core.state[b, i, 3] = v[1]
            return step_f

        step = build_step(feats, root_type)
        core = Core(state=a["state"], params=a["params"], nbr=a["nbr"], h=SCAL["h"])
        if feats:
            root = root_type(**{f.name: f.fill(a) for f in feats})
            step(core, root)
        else:
            step(core)
    elif variant == "static-flags":
        Root = ti.types.argpack(prox=Prox.pack, comm=Comm.pack, noise=Noise.pack)

        @ti.kernel
        def step_flags(core: Core, fp: Root, prox: ti.template(), comm: ti.template(),
                       noise: ti.template()):
            for b in range(core.state.shape[0]):
                for _k in range(K):
                    for i in range(core.state.shape[1]):
                        j = core.nbr[i]
                        msg = core_message(core.state, b, j)
                        if ti.static(comm):
                            msg = comm_message(fp.comm, msg, b, j)
                        u = ti.Vector([0.0, 0.0])
                        if ti.static(prox):
                            u = prox_control(fp.prox, u, b, i)
                        if ti.static(noise):
                            u = noise_control(fp.noise, u, b, i)
                        x, v = core_step(core, b, i, msg, u)
                        core.state[b, i, 0] = x[0]
                        core.state[b, i, 1] = x[1]
                        core.state[b, i, 2] = v[0]
                        core.state[b, i, 3] = v[1]

        core = Core(state=a["state"], params=a["params"], nbr=a["nbr"], h=SCAL["h"])
        root = Root(prox=Prox.fill(a), comm=Comm.fill(a), noise=Noise.fill(a))
        step_flags(core, root, "prox" in active, "comm" in active, "noise" in active)
    else:  # positional, today's style: a full flag and run-time switches
        @ti.func
        def pos_core_step(state: ti.template(), params: ti.template(), h, b, i, msg, u_extra):
            x = ti.Vector([state[b, i, 0], state[b, i, 1]])
            v = ti.Vector([state[b, i, 2], state[b, i, 3]])
            resid = msg - x
            u = -params[i, 0] * (x - msg) - params[i, 1] * v + params[i, 2] * ti.tanh(resid)
            u = law_terms(u, x, v, params[i, 2])
            u = u + u_extra
            return x + h * v, v + h * u

        @ti.kernel
        def step_pos(state: f64_3, params: f64_2, nbr: i32_1, scal: f64_1, acc: f64_3,
                     held: f64_3, w: f64_3, full: ti.template()):
            for b in range(state.shape[0]):
                for _k in range(K):
                    for i in range(state.shape[1]):
                        j = nbr[i]
                        msg = core_message(state, b, j)
                        u = ti.Vector([0.0, 0.0])
                        if ti.static(full):
                            if scal[2] > 0.0:
                                msg = (1.0 - scal[2]) * msg + scal[2] * ti.Vector([held[b, j, 0], held[b, j, 1]])
                            if scal[1] > 0.0:
                                u = u + scal[1] * ti.Vector([acc[b, i, 0], acc[b, i, 1]])
                            if scal[3] > 0.0:
                                u = u + scal[3] * ti.Vector([w[b, i, 0], w[b, i, 1]])
                        x, v = pos_core_step(state, params, scal[0], b, i, msg, u)
                        state[b, i, 0] = x[0]
                        state[b, i, 1] = x[1]
                        state[b, i, 2] = v[0]
                        state[b, i, 3] = v[1]

        scal = np.array([SCAL["h"], SCAL["k_prox"] if "prox" in active else 0.0,
                         SCAL["mix"] if "comm" in active else 0.0,
                         SCAL["d"] if "noise" in active else 0.0])
        step_pos(a["state"], a["params"], a["nbr"], scal, a["acc"], a["held"], a["w"],
                 bool(active))
    ti.sync()
    first = time.perf_counter() - t0
    digest = hashlib.sha256(a["state"].tobytes()).hexdigest()[:16]
    return dict(variant=variant, active=sorted(active), first_launch_s=round(first, 3), unroll=UNROLL,
                state_sha=digest)


def cache_bytes(path):
    return sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(path) for f in fs)


def cache_kernels(path):
    """The compiled-kernel files of an offline cache folder and their modification times."""
    return {os.path.join(d, f): os.path.getmtime(os.path.join(d, f))
            for d, _, fs in os.walk(path) for f in fs if f.endswith(".tic")}


def driver():
    sets = [(), ("prox",), ("comm",), ("prox", "comm", "noise")]
    print("uptime before:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    print(f"fast_math {FAST_MATH}, unroll {UNROLL}; fresh = first launch on an empty offline cache, "
          "cached = the same in a second process")
    rows = []
    for active in sets:
        for variant in ("positional", "registry", "static-flags"):
            cache = tempfile.mkdtemp(prefix="probe_cache_")
            runs = []
            for attempt in ("fresh", "cached"):
                env = dict(os.environ, PROBE_CACHE=cache)
                r = subprocess.run([sys.executable, __file__, "--variant", variant,
                                    "--active", ",".join(active)], capture_output=True,
                                   text=True, env=env, timeout=600)
                if r.returncode != 0:
                    runs.append(dict(error=r.stderr.strip().splitlines()[-1][:160]))
                    continue
                out = json.loads(r.stdout.strip().splitlines()[-1])
                out["cache_kib"] = round(cache_bytes(cache) / 1024)
                out["kernels"] = cache_kernels(cache)
                runs.append(out)
            rows.append((active, variant, runs))
            fresh, cached = runs
            if "error" in fresh:
                print(f"{'+'.join(active) or 'none':18s} {variant:13s} FAILS {fresh['error']}")
                continue
            n_k = len(fresh["kernels"])
            hit = (f"hit: {n_k} kernel file(s), none added or rewritten"
                   if cached.get("kernels") == fresh["kernels"] else "MISS")
            print(f"{'+'.join(active) or 'none':18s} {variant:13s} fresh {fresh['first_launch_s']:6.2f} s"
                  f"  cached {cached.get('first_launch_s', float('nan')):5.2f} s ({hit})"
                  f"  cache {fresh['cache_kib']:5d} KiB  state {fresh['state_sha']}")
    print("\nsame state across the variants of each feature set:")
    for active in sets:
        shas = {v: r[0].get("state_sha") for a, v, r in rows if a == active}
        same = len(set(shas.values())) == 1
        print(f"  {'+'.join(active) or 'none':18s} {'identical' if same else 'DIFFER'} {shas}")
    print("uptime after: ", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--driver", action="store_true")
    ap.add_argument("--variant", choices=("positional", "registry", "static-flags"))
    ap.add_argument("--active", default="")
    args = ap.parse_args()
    if args.driver:
        driver()
        return
    active = tuple(x for x in args.active.split(",") if x)
    print(json.dumps(run_variant(args.variant, active)))


if __name__ == "__main__":
    main()
