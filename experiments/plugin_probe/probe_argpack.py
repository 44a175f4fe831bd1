"""What Taichi 1.7.4's CPU backend accepts in ``ti.types.argpack`` kernel arguments.

Each check is run on its own and reports ``ok`` with what it showed, or ``FAILS`` with the
error's first line; nothing here stops at the first failure. Run from the repository root::

    python experiments/plugin_probe/probe_argpack.py > experiments/plugin_probe/probe_argpack.txt

Checks (the names printed):

* ``ndarray-members``: an argpack holding NumPy arrays (f64 1-4 dims, i32, i64) and scalars
  (f64, i32) read and written by a kernel; the writes reach the caller's NumPy arrays.
* ``ti-ndarray-members``: the same with ``ti.ndarray`` members.
* ``pack-into-func``: the whole argpack passed to a ``ti.func`` as ``ti.template()``, which
  indexes its members.
* ``pack-into-untyped-func``: the same with an unannotated ``ti.func`` parameter.
* ``members-into-func``: members passed one by one into ``ti.func``s (``ti.template()``).
* ``half-wrapper``: a Python wrapper over a member (like ``double_buffer.Half``) inside a func.
* ``nested``: an argpack of argpacks (one per feature), read at two depths, and passed whole
  into a func that reaches the inner pack.
* ``static-member``: ``ti.static`` over a tuple of pack names to loop over features.
* ``scalar-change-no-recompile``: changing a scalar member between launches: the new value is
  seen, and the kernel's compiled-instance count does not grow.
* ``shape-change-no-recompile``: a member array of another shape (same dtype and ndim).
* ``dtype-change-recompiles``: a member of another dtype (ndim-only annotation) compiles a new
  instance, as a positional argument does.
* ``template-flag``: a ``ti.template()`` flag next to the pack, one instance per flag value.
* ``two-packs-one-member-name``: two top-level packs whose ndarray members share a name (also
  two packs of one type). Taichi 1.7.4 names a top-level pack's ndarray member
  ``"__argpack_" + member`` without the pack's name, so the second overwrites the first.
* ``nested-one-type-twice``: a root pack holding two packs of one type (names are prefixed
  there: this works).
* ``nested-internal-name-clash``: a root pack of pack ``a`` with member ``b_c`` and pack ``a_b``
  with member ``c``, names that would coincide if Taichi joined pack and member names with one
  ``_`` (it names them ``__argpack_a_a_b_c`` and ``__argpack_a_b_a_b_c``: no clash).
* ``mixed-nesting-order``: a pack holding an ndarray, then a pack with an ndarray, then an
  ndarray. Taichi 1.7.4 declares the nested pack's arrays first but binds the arrays at launch
  in member order, so the arrays are bound to the wrong members.
* ``mixed-nesting-other-ndim``: the same with a 2-d inner array, run in a child process.
* ``dataclass-arg``: a ``ti.dataclass`` of scalars as a kernel argument (one slot, however many
  fields), its values changed between launches without a new instance.
* ``dataclass-in-pack``: the same struct as a member of an argpack beside ndarrays.
* ``empty-pack``: an argpack type with no members as a kernel argument.
* ``arg-limit``: how many arguments a kernel takes, counting argpack members (Taichi 1.7.4's
  launcher counts every element, packs and their members included, against 64 on CPU).
"""

import platform
import sys
import traceback

import numpy as np
import taichi as ti

ti.init(arch=ti.cpu, default_fp=ti.f64, offline_cache=False, log_level=ti.ERROR)

RESULTS = []


def check(name):
    def deco(fn):
        try:
            msg = fn()
            RESULTS.append((name, "ok", msg or ""))
        except Exception as exc:  # noqa: BLE001 - a probe reports every failure
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[-1]
            RESULTS.append((name, "FAILS", f"{type(exc).__name__}: {first[:200]}"))
            traceback.print_exc(file=sys.stderr)
        return fn
    return deco


def n_instances(kernel):
    """Compiled instances of a kernel (Taichi's per-kernel template mapper)."""
    return len(kernel._primal.compiled_kernels)


f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
f64_3 = ti.types.ndarray(dtype=ti.f64, ndim=3)
f64_4 = ti.types.ndarray(dtype=ti.f64, ndim=4)
i32_1 = ti.types.ndarray(dtype=ti.i32, ndim=1)
i64_1 = ti.types.ndarray(dtype=ti.i64, ndim=1)
any_3 = ti.types.ndarray(ndim=3)

Core = ti.types.argpack(state=f64_4, params=f64_3, off=f64_2, a0=f64_1, idx=i32_1, ctrl=i64_1,
                        gain=ti.f64, n=ti.i32)


def make_core(b=2, n=5):
    return dict(state=np.zeros((2, b, n, 20)), params=np.ones((b, n, 18)),
                off=np.zeros((n, 2)), a0=np.arange(n, dtype=np.float64),
                idx=np.arange(n, dtype=np.int32), ctrl=np.array([7, 0], dtype=np.int64))


@ti.kernel
def k_core(p: Core):
    for b in range(p.state.shape[1]):
        for i in range(p.n):
            p.state[0, b, i, 0] = p.gain * p.params[b, i, 3] + p.a0[i] + ti.cast(p.idx[i], ti.f64)
            p.state[1, b, i, 1] = ti.cast(p.ctrl[0], ti.f64) + p.off[i, 1]


@check("ndarray-members")
def _():
    a = make_core()
    pack = Core(**a, gain=2.5, n=5)
    k_core(pack)
    want0 = 2.5 * 1.0 + np.arange(5) * 2.0
    assert np.array_equal(a["state"][0, 1, :, 0], want0), a["state"][0, 1, :, 0]
    assert np.array_equal(a["state"][1, 0, :, 1], np.full(5, 7.0))
    return "kernel writes reach the NumPy arrays held by the pack (no copy)"


@check("ti-ndarray-members")
def _():
    a = make_core()
    t = {k: ti.ndarray(dtype=ti.f64 if v.dtype == np.float64 else
                       (ti.i32 if v.dtype == np.int32 else ti.i64), shape=v.shape)
         for k, v in a.items()}
    for k, v in a.items():
        t[k].from_numpy(v)
    k_core(Core(**t, gain=2.5, n=5))
    got = t["state"].to_numpy()[0, 1, :, 0]
    assert np.array_equal(got, 2.5 + np.arange(5) * 2.0), got
    return "ti.ndarray members work too (same compiled instance family)"


@ti.func
def f_untyped(p, b, i):
    return p.gain * p.params[b, i, 3]


@ti.func
def f_template(p: ti.template(), b, i):
    p.state[0, b, i, 2] = p.gain * p.params[b, i, 3] + 1.0


Pk = ti.types.argpack(state=f64_4, params=f64_3, gain=ti.f64)


@ti.kernel
def k_pack_into_func(p: Pk):
    for b in range(p.state.shape[1]):
        for i in range(p.state.shape[2]):
            f_template(p, b, i)


@check("pack-into-func")
def _():
    a = make_core()
    k_pack_into_func(Pk(state=a["state"], params=a["params"], gain=3.0))
    assert np.array_equal(a["state"][0, :, :, 2], np.full((2, 5), 4.0))
    return "pack passed whole to a ti.func as ti.template(), members indexed inside"


@ti.kernel
def k_pack_untyped(p: Pk):
    for b in range(p.state.shape[1]):
        for i in range(p.state.shape[2]):
            p.state[0, b, i, 2] = f_untyped(p, b, i)


@check("pack-into-untyped-func")
def _():
    a = make_core()
    k_pack_untyped(Pk(state=a["state"], params=a["params"], gain=3.0))
    assert np.array_equal(a["state"][0, :, :, 2], np.full((2, 5), 3.0))
    return "pack passed to a ti.func parameter without annotation"


@ti.func
def f_members(state: ti.template(), params: ti.template(), gain, b, i):
    state[0, b, i, 3] = gain * params[b, i, 0]


@ti.kernel
def k_members_into_func(p: Pk):
    for b in range(p.state.shape[1]):
        for i in range(p.state.shape[2]):
            f_members(p.state, p.params, p.gain, b, i)


@check("members-into-func")
def _():
    a = make_core()
    k_members_into_func(Pk(state=a["state"], params=a["params"], gain=-2.0))
    assert np.array_equal(a["state"][0, :, :, 3], np.full((2, 5), -2.0))
    return "members passed one by one (ti.template() arrays, scalar by value)"


sys.path.insert(0, ".")
try:
    from ti_encircle.backends.taichi.double_buffer import Half
except Exception:  # noqa: BLE001 - the probe stands alone if the package moves
    Half = None


@ti.func
def f_half(src: ti.template(), dst: ti.template(), b, i):
    dst[b, i, 4] = src[b, i, 4] + 1.0


@ti.kernel
def k_half(p: Pk, par: ti.i32):
    for b in range(p.state.shape[1]):
        for i in range(p.state.shape[2]):
            f_half(Half(p.state, par), Half(p.state, 1 - par), b, i)


@check("half-wrapper")
def _():
    if Half is None:
        raise RuntimeError("ti_encircle.backends.taichi.double_buffer.Half not importable")
    a = make_core()
    a["state"][0, :, :, 4] = 10.0
    k_half(Pk(state=a["state"], params=a["params"], gain=0.0), 0)
    assert np.array_equal(a["state"][1, :, :, 4], np.full((2, 5), 11.0))
    return "double_buffer.Half over a pack member, passed to a func as ti.template()"


Prox = ti.types.argpack(acc=f64_3, on=ti.i32, radius=ti.f64)
Comm = ti.types.argpack(held=f64_3, deliv=ti.types.ndarray(dtype=ti.i32, ndim=2), on=ti.i32,
                        p_loss=ti.f64)
Features = ti.types.argpack(prox=Prox, comm=Comm)


@ti.func
def f_feature_hook(feat: ti.template(), b, i):
    v = 0.0
    if feat.prox.on == 1:
        v += feat.prox.radius * feat.prox.acc[b, i, 0]
    if feat.comm.on == 1:
        v += feat.comm.p_loss * feat.comm.held[b, i, 0] + ti.cast(feat.comm.deliv[b, i], ti.f64)
    return v


@ti.kernel
def k_nested(core: Pk, feat: Features):
    for b in range(core.state.shape[1]):
        for i in range(core.state.shape[2]):
            core.state[0, b, i, 5] = f_feature_hook(feat, b, i) + feat.prox.acc[b, i, 1]


@check("nested")
def _():
    a = make_core()
    acc = np.ones((2, 5, 3))
    held = np.full((2, 5, 3), 2.0)
    deliv = np.ones((2, 5), dtype=np.int32)
    feat = Features(prox=Prox(acc=acc, on=1, radius=0.5),
                    comm=Comm(held=held, deliv=deliv, on=1, p_loss=0.25))
    k_nested(Pk(state=a["state"], params=a["params"], gain=0.0), feat)
    assert np.array_equal(a["state"][0, :, :, 5], np.full((2, 5), 0.5 + 0.5 + 1.0 + 1.0))
    return "argpack of argpacks with ndarray members at depth 2, passed whole into a func"


NAMES = ("prox", "comm")


@ti.kernel
def k_static_names(core: Pk, feat: Features):
    for b in range(core.state.shape[1]):
        for i in range(core.state.shape[2]):
            s = 0.0
            for name in ti.static(NAMES):
                s += ti.cast(getattr(feat, name).on, ti.f64)
            core.state[0, b, i, 6] = s


@check("static-member")
def _():
    a = make_core()
    feat = Features(prox=Prox(acc=np.ones((2, 5, 3)), on=1, radius=0.5),
                    comm=Comm(held=np.ones((2, 5, 3)), deliv=np.ones((2, 5), dtype=np.int32),
                              on=0, p_loss=0.0))
    k_static_names(Pk(state=a["state"], params=a["params"], gain=0.0), feat)
    assert np.array_equal(a["state"][0, :, :, 6], np.full((2, 5), 1.0))
    return "getattr(pack, name) under ti.static over a tuple of feature names"


@check("scalar-change-no-recompile")
def _():
    a = make_core()
    pack = Pk(state=a["state"], params=a["params"], gain=1.0)
    k_members_into_func(pack)
    n0 = n_instances(k_members_into_func)
    seen = []
    for g in (5.0, 7.0):
        pack.gain = g
        k_members_into_func(pack)
        seen.append(float(a["state"][0, 0, 0, 3]))
    fresh = Pk(state=a["state"], params=a["params"], gain=9.0)  # a new pack object
    k_members_into_func(fresh)
    seen.append(float(a["state"][0, 0, 0, 3]))
    n1 = n_instances(k_members_into_func)
    assert seen == [5.0, 7.0, 9.0], seen
    assert n1 == n0, (n0, n1)
    return f"values seen {seen}; compiled instances {n0} -> {n1} (set in place and new pack)"


@check("shape-change-no-recompile")
def _():
    n0 = n_instances(k_members_into_func)
    s2 = np.zeros((2, 3, 7, 20))
    k_members_into_func(Pk(state=s2, params=np.ones((3, 7, 18)), gain=2.0))
    n1 = n_instances(k_members_into_func)
    assert n1 == n0 and np.all(s2[0, :, :, 3] == 2.0)
    return f"instances {n0} -> {n1} for (2, 3, 7, 20) after (2, 2, 5, 20)"


PAny = ti.types.argpack(x=any_3)


@ti.kernel
def k_any(p: PAny):
    for i in range(p.x.shape[0]):
        p.x[i, 0, 0] = p.x[i, 0, 0] + 1


@check("dtype-change-recompiles")
def _():
    x64 = np.zeros((3, 1, 1))
    x32 = np.zeros((3, 1, 1), dtype=np.float32)
    k_any(PAny(x=x64))
    n0 = n_instances(k_any)
    k_any(PAny(x=x32))
    n1 = n_instances(k_any)
    k_any(PAny(x=x64))
    n2 = n_instances(k_any)
    assert x64[0, 0, 0] == 2.0 and x32[0, 0, 0] == 1.0
    return f"instances {n0} -> {n1} (f32 member) -> {n2} (f64 again): one per dtype, as positional"


@ti.kernel
def k_flag(p: Pk, full: ti.template()):
    for b in range(p.state.shape[1]):
        for i in range(p.state.shape[2]):
            p.state[0, b, i, 7] = 1.0
            if ti.static(full):
                p.state[0, b, i, 7] += p.gain


@check("template-flag")
def _():
    a = make_core()
    pack = Pk(state=a["state"], params=a["params"], gain=4.0)
    k_flag(pack, False)
    off = float(a["state"][0, 0, 0, 7])
    k_flag(pack, True)
    on = float(a["state"][0, 0, 0, 7])
    k_flag(pack, False)
    assert (off, on) == (1.0, 5.0)
    return f"ti.template() flag beside a pack: off {off}, on {on}; instances {n_instances(k_flag)}"


PA = ti.types.argpack(x=f64_1, s=ti.f64)
PB = ti.types.argpack(x=f64_1, t=ti.f64)


@ti.kernel
def k_two_packs_one_name(p: PA, q: PB):
    p.x[0] += 1.0
    q.x[0] += 2.0


@check("two-packs-one-member-name")
def _():
    x, y = np.zeros(1), np.zeros(1)
    k_two_packs_one_name(PA(x=x, s=0.0), PB(x=y, t=0.0))
    return f"x {x[0]}, y {y[0]}"


PN = ti.types.argpack(f0=PA, f1=PA)


@ti.kernel
def k_nested_twice(n: PN):
    n.f0.x[0] += n.f1.s
    n.f1.x[0] += n.f0.s


@check("nested-one-type-twice")
def _():
    x, y = np.zeros(1), np.zeros(1)
    k_nested_twice(PN(f0=PA(x=x, s=1.0), f1=PA(x=y, s=2.0)))
    assert (x[0], y[0]) == (2.0, 1.0), (x[0], y[0])
    return "root pack of two packs of one type: each member bound to its own array"


PClash1 = ti.types.argpack(b_c=f64_1)
PClash2 = ti.types.argpack(c=f64_1)
PClash = ti.types.argpack(a=PClash1, a_b=PClash2)


@ti.kernel
def k_clash(r: PClash):
    r.a.b_c[0] += 1.0
    r.a_b.c[0] += 2.0


@check("nested-internal-name-clash")
def _():
    x, y = np.zeros(1), np.zeros(1)
    k_clash(PClash(a=PClash1(b_c=x), a_b=PClash2(c=y)))
    got = (float(x[0]), float(y[0]))
    if got != (1.0, 2.0):
        raise RuntimeError(f"arrays misbound: want (1.0, 2.0), got {got}")
    return f"x, y = {got}"


PInner = ti.types.argpack(b=f64_1)
PMixed = ti.types.argpack(a=f64_1, inner=PInner, c=f64_1)


@ti.kernel
def k_mixed(m: PMixed):
    m.a[0] += 1.0
    m.inner.b[0] += 10.0
    m.c[0] += 100.0


@check("mixed-nesting-order")
def _():
    a, b, c = np.zeros(1), np.zeros(1), np.zeros(1)
    k_mixed(PMixed(a=a, inner=PInner(b=b), c=c))
    got = (float(a[0]), float(b[0]), float(c[0]))
    if got != (1.0, 10.0, 100.0):
        raise RuntimeError(f"arrays misbound: want a, b, c = (1.0, 10.0, 100.0), got {got}")
    return f"a, b, c = {got}"


CHILD = """
import numpy as np, taichi as ti
ti.init(arch=ti.cpu, default_fp=ti.f64, offline_cache=False, log_level=ti.ERROR)
f1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
f2 = ti.types.ndarray(dtype=ti.f64, ndim=2)
Inner = ti.types.argpack(b=f2)
Mixed = ti.types.argpack(a=f1, inner=Inner, c=f1)
@ti.kernel
def k(m: Mixed):
    m.a[0] += 1.0
    m.inner.b[0, 0] += 10.0
    m.c[0] += 100.0
a, b, c = np.zeros(1), np.zeros((1, 1)), np.zeros(1)
k(Mixed(a=a, inner=Inner(b=b), c=c))
print(a[0], b[0, 0], c[0])
"""


@check("mixed-nesting-other-ndim")
def _():
    import os
    import subprocess
    import tempfile
    d = tempfile.mkdtemp()
    path = os.path.join(d, "child.py")
    with open(path, "w") as fh:
        fh.write(CHILD)
    r = subprocess.run([sys.executable, path], capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        raise RuntimeError(f"child process exit status {r.returncode}"
                           + (" (SIGSEGV)" if r.returncode in (-11, 139) else ""))
    return "child printed " + r.stdout.strip().splitlines()[-1]


@ti.dataclass
class SafetyParams:
    radius: ti.f64
    gain: ti.f64
    damping: ti.f64
    max_accel: ti.f64
    avoid_target: ti.i32


@ti.kernel
def k_dataclass(x: f64_1, sp: SafetyParams):
    for i in range(x.shape[0]):
        x[i] = sp.gain * sp.radius + ti.cast(sp.avoid_target, ti.f64)


@check("dataclass-arg")
def _():
    x = np.zeros(3)
    seen = []
    for g in (2.0, 3.0):
        k_dataclass(x, SafetyParams(radius=0.5, gain=g, damping=0.0, max_accel=1.0, avoid_target=1))
        seen.append(float(x[0]))
    assert seen == [2.0, 2.5], seen
    return f"values seen {seen}; instances {n_instances(k_dataclass)}"


PS = ti.types.argpack(x=f64_1, sp=SafetyParams)


@ti.kernel
def k_dataclass_pack(p: PS):
    for i in range(p.x.shape[0]):
        p.x[i] = p.sp.gain * p.sp.radius


@check("dataclass-in-pack")
def _():
    x = np.zeros(3)
    pack = PS(x=x, sp=SafetyParams(radius=0.5, gain=4.0, damping=0.0, max_accel=1.0, avoid_target=0))
    k_dataclass_pack(pack)
    first = float(x[0])
    pack.sp = SafetyParams(radius=0.5, gain=6.0, damping=0.0, max_accel=1.0, avoid_target=0)
    k_dataclass_pack(pack)
    assert (first, float(x[0])) == (2.0, 3.0), (first, x[0])
    return f"struct member of a pack: {first} then {float(x[0])}; instances {n_instances(k_dataclass_pack)}"


@check("empty-pack")
def _():
    PEmpty = ti.types.argpack()  # the type alone (Taichi 1.7.4 raises here)

    @ti.kernel
    def k_empty(x: f64_1, e: PEmpty):
        x[0] = 1.0

    x = np.zeros(1)
    k_empty(x, PEmpty())
    assert x[0] == 1.0
    return "an argpack without members is accepted"


def limit_kernel(n_pos, n_pack):
    """A kernel of ``n_pos`` positional f64_1 arrays and one pack of ``n_pack`` f64_1 members."""
    P = ti.types.argpack(**{f"m{j}": f64_1 for j in range(n_pack)}) if n_pack else None
    names = [f"a{j}" for j in range(n_pos)]
    src = "def k(" + ", ".join([f"{n}: f64_1" for n in names] + (["p: P"] if P else [])) + "):\n"
    src += "    for i in range(1):\n"
    src += "        " + (names[0] if names else "p.m0") + "[0] = 1.0\n"
    env = {"f64_1": f64_1, "P": P, "ti": ti}
    exec(src, env)  # noqa: S102 - a generated signature is what is being probed
    # ti.kernel reads the source of the function: write it to a module file
    import importlib.util
    import os
    import tempfile
    d = tempfile.mkdtemp()
    path = os.path.join(d, f"gen_{n_pos}_{n_pack}.py")
    with open(path, "w") as fh:
        fh.write("import taichi as ti\n" + src)
    spec = importlib.util.spec_from_file_location(f"gen_{n_pos}_{n_pack}", path)
    mod = importlib.util.module_from_spec(spec)
    mod.f64_1, mod.P = f64_1, P
    spec.loader.exec_module(mod)
    k = ti.kernel(mod.k)
    args = [np.zeros(1) for _ in range(n_pos)]
    if P:
        args.append(P(**{f"m{j}": np.zeros(1) for j in range(n_pack)}))
    k(*args)
    return True


@check("arg-limit")
def _():
    out = []
    for n_pos, n_pack in ((63, 0), (64, 0), (65, 0), (0, 62), (0, 63), (0, 64), (30, 33), (30, 34)):
        try:
            limit_kernel(n_pos, n_pack)
            out.append(f"{n_pos}+pack({n_pack}) ok")
        except Exception as exc:  # noqa: BLE001
            out.append(f"{n_pos}+pack({n_pack}) {type(exc).__name__}")
    return "; ".join(out)


if __name__ == "__main__":
    print(f"taichi {ti.__version__}, python {platform.python_version()}, {platform.machine()}")
    for name, status, msg in RESULTS:
        print(f"{name:28s} {status:5s} {msg}")
