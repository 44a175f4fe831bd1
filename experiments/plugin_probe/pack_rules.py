"""The root argpack a registry may build on Taichi 1.7.4, and the layouts it must refuse.

``root_pack(features, n_core)`` builds ``argpack(<feature>=argpack(<member>=...), ...)`` from
each active feature's members and refuses, with a message naming the feature, every layout that
``probe_argpack.py`` found unsafe or impossible:

* a member that is itself a pack (a pack mixing arrays with nested packs binds arrays to the
  wrong members: the ``mixed-nesting-order`` case), or anything but an ndarray, a scalar type or
  a ``ti.dataclass``;
* a feature without members (Taichi cannot make an empty pack type);
* more than 64 argument elements in all (``core`` positional elements + the root pack + each
  feature pack + each member; Taichi's CPU launcher counts every one).

Only one root pack is ever a kernel parameter, so member names may repeat across features: Taichi
names a nested member ``__argpack_<feature>_<feature>_<member>``, which keeps them apart (two
*top-level* packs sharing a member name fail to compile; ``probe_argpack.py``,
``nested-internal-name-clash``, tries the nearest clash of nested names and finds none).

Run as a script, it builds a root of three features whose members repeat names and differ in
rank and dtype, launches a kernel in a child process (a misbinding of ranks would crash it), checks
every array got its own writes, and prints the refusals of the unsafe layouts::

    python experiments/plugin_probe/pack_rules.py > experiments/plugin_probe/pack_rules.txt
"""

import subprocess
import sys

import taichi as ti
from taichi.lang.argpack import ArgPackType
from taichi.lang.struct import StructType
from taichi.types import ndarray_type, primitive_types

#: Taichi 1.7.4's limit of argument elements per kernel on the CPU backend.
MAX_ELEMENTS = 64


class PackLayoutError(ValueError):
    """A feature's members cannot go into the root pack safely."""


def _kind(anno):
    if isinstance(anno, ArgPackType):
        return "pack"
    if isinstance(anno, ndarray_type.NdarrayType):
        return "ndarray"
    if isinstance(anno, StructType):
        return "struct"
    if anno in primitive_types.all_types or id(anno) in primitive_types.type_ids:
        return "scalar"
    return type(anno).__name__


def root_pack(features: dict, n_core: int):
    """The root pack type of the active features.

    Parameters
    ----------
    features : dict
        Feature name -> {member name -> Taichi annotation}, in registry order.
    n_core : int
        The kernel's other argument elements (the positional core arrays).

    Returns
    -------
    ArgPackType or None
        None where no feature is active (the kernel then takes no pack parameter).
    """
    if not features:
        return None
    total = n_core + 1
    for name, members in features.items():
        if not members:
            raise PackLayoutError(f"feature {name!r}: a feature pack needs at least one member "
                                  "(Taichi 1.7.4 cannot make an empty argpack type)")
        for m, anno in members.items():
            kind = _kind(anno)
            if kind == "pack":
                raise PackLayoutError(f"feature {name!r}: member {m!r} is a pack; a feature pack "
                                      "holds arrays and scalars only (Taichi 1.7.4 misbinds "
                                      "arrays in packs that mix arrays and nested packs)")
            if kind not in ("ndarray", "scalar", "struct"):
                raise PackLayoutError(f"feature {name!r}: member {m!r} is of type {kind}; use an "
                                      "ndarray, a scalar type or a ti.dataclass")
        total += 1 + len(members)
    if total > MAX_ELEMENTS:
        raise PackLayoutError(f"{total} kernel argument elements (core {n_core}, the root pack, "
                              + ", ".join(f"{n} {1 + len(m)}" for n, m in features.items())
                              + f"): Taichi's CPU backend takes at most {MAX_ELEMENTS}; move "
                              "scalars into the feature's packed parameter array")
    return ti.types.argpack(**{n: ti.types.argpack(**m) for n, m in features.items()})


CHILD = r"""
import sys
import numpy as np
import taichi as ti
sys.path.insert(0, "experiments/plugin_probe")
from pack_rules import root_pack
ti.init(arch=ti.cpu, default_fp=ti.f64, offline_cache=False, log_level=ti.ERROR)
f1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
f3 = ti.types.ndarray(dtype=ti.f64, ndim=3)
i2 = ti.types.ndarray(dtype=ti.i32, ndim=2)
feats = {"proximity": {"prm": f1, "acc": f3},
         "communication": {"prm": f1, "held": f3, "deliv": i2},
         "rotation": {"prm": f1, "omega": ti.f64}}
Root = root_pack(feats, n_core=2)
f64_2 = ti.types.ndarray(dtype=ti.f64, ndim=2)

@ti.kernel
def k(x: f64_2, y: f1, fp: Root):
    x[0, 0] = 1.0
    y[0] = 2.0
    fp.proximity.prm[0] = 10.0
    fp.proximity.acc[0, 0, 0] = 11.0
    fp.communication.prm[0] = 20.0
    fp.communication.held[0, 0, 0] = 21.0
    fp.communication.deliv[0, 0] = 22
    fp.rotation.prm[0] = 30.0 + fp.rotation.omega

a = {n: np.zeros(s, dtype=d) for n, s, d in (
    ("x", (1, 1), np.float64), ("y", (1,), np.float64), ("pp", (3,), np.float64),
    ("acc", (1, 1, 2), np.float64), ("cp", (2,), np.float64), ("held", (1, 1, 2), np.float64),
    ("deliv", (1, 1), np.int32), ("rp", (4,), np.float64))}
P, C, R = Root.members["proximity"], Root.members["communication"], Root.members["rotation"]
fp = Root(proximity=P(prm=a["pp"], acc=a["acc"]),
          communication=C(prm=a["cp"], held=a["held"], deliv=a["deliv"]),
          rotation=R(prm=a["rp"], omega=0.5))
k(a["x"], a["y"], fp)
got = [a["x"][0, 0], a["y"][0], a["pp"][0], a["acc"][0, 0, 0], a["cp"][0], a["held"][0, 0, 0],
       a["deliv"][0, 0], a["rp"][0]]
want = [1.0, 2.0, 10.0, 11.0, 20.0, 21.0, 22, 30.5]
print("bound right" if got == want else f"MISBOUND {got}")
"""


def main():
    import os
    import tempfile

    path = os.path.join(tempfile.mkdtemp(prefix="pack_rules_"), "child.py")  # ti.kernel reads source
    with open(path, "w") as fh:
        fh.write(CHILD)
    r = subprocess.run([sys.executable, path], capture_output=True, text=True, timeout=300)
    out = r.stdout.strip().splitlines()[-1] if r.stdout.strip() else r.stderr.strip()[-300:]
    print(f"safe root (3 features, member names repeated, ranks 1-3, f64 and i32): exit "
          f"{r.returncode}: {out}")
    f1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
    inner = ti.types.argpack(b=f1)
    for label, feats, n_core in (
        ("a nested pack inside a feature pack", {"proximity": {"a": f1, "inner": inner}}, 16),
        ("a feature without members", {"rotation": {}}, 16),
        ("too many elements", {f"f{j}": {f"m{q}": f1 for q in range(9)} for j in range(5)}, 16),
        ("a Python object as a member", {"proximity": {"a": object()}}, 16),
    ):
        try:
            root_pack(feats, n_core)
            print(f"{label}: accepted (WRONG)")
        except PackLayoutError as exc:
            print(f"{label}: refused: {exc}")
    print("no active feature:", root_pack({}, 16))


if __name__ == "__main__":
    main()
