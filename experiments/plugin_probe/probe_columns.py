"""Named columns over a packed parameter array: a prototype, and what Taichi compiles from it.

``Columns`` gives every column of a packed f64 array a name, once (``PRM.gain`` is the index of
``gain``), packs values by name and views an array by name. The probe checks that a kernel
reading ``prm[PRM.gain]`` compiles to the same kernel as one reading ``prm[P_GAIN]`` (today's
form) or ``prm[4]``: each form is written into a module file of its own, all three with one
kernel name, and run in its own process on one offline cache folder; if the cache holds one
kernel file after the three, the compiled kernel (and the cache key) did not change::

    python experiments/plugin_probe/probe_columns.py > experiments/plugin_probe/probe_columns.txt
"""

import os
import subprocess
import sys
import tempfile

import numpy as np


class Columns:
    """Named columns of a packed float64 array: the index of each name, defined once.

    ``Columns("safety", ("radius", "gain"))`` has ``.radius == 0``, ``.gain == 1``,
    ``.width == 2``; ``pack(radius=.., gain=..)`` returns the array (every field by name);
    ``view(array)`` reads and writes the columns of an array of shape (..., width) by name.
    """

    def __init__(self, name: str, fields: tuple[str, ...]):
        if len(set(fields)) != len(fields):
            raise ValueError(f"{name}: a column name is given twice in {fields}")
        self.name = name
        self.fields = tuple(fields)
        self.width = len(fields)
        for i, f in enumerate(fields):
            setattr(self, f, i)

    def pack(self, **values) -> np.ndarray:
        missing = [f for f in self.fields if f not in values]
        extra = [k for k in values if k not in self.fields]
        if missing or extra:
            raise ValueError(f"{self.name}: missing columns {missing}, unknown {extra}")
        return np.array([float(values[f]) for f in self.fields])

    def view(self, array):
        cols = self

        class View:
            def __getattr__(self, key):
                return array[..., getattr(cols, key)]

            def __setattr__(self, key, value):
                array[..., getattr(cols, key)] = value

        return View()


# the names of today's proximity parameters (backends/taichi/proximity.py, P_*)
PRM = Columns("safety", ("inv_h", "search2", "coll2", "radius", "gain", "max_accel", "target",
                         "mask", "block", "wx", "wy", "damping", "list2", "move2"))

KERNEL = '''
import numpy as np
import taichi as ti
import sys
sys.path.insert(0, "experiments/plugin_probe")
from probe_columns import PRM
P_GAIN, P_DS = 4, 3
ti.init(arch=ti.cpu, default_fp=ti.f64, fast_math=False, log_level=ti.ERROR,
        offline_cache=True, offline_cache_file_path=sys.argv[1])
f64_1 = ti.types.ndarray(dtype=ti.f64, ndim=1)
{pad}
@ti.kernel
def k_push(x: f64_1, prm: f64_1):
    for i in range(x.shape[0]):
        x[i] = prm[{gain}] * (1.0 - x[i] / prm[{ds}]) ** 2

x = np.linspace(0.0, 1.0, 8)
prm = PRM.pack(inv_h=1, search2=1, coll2=1, radius=2.0, gain=3.0, max_accel=1, target=1, mask=1,
               block=1, wx=1, wy=1, damping=0, list2=1, move2=1)
k_push(x, prm)
print(x.tobytes().hex()[:32])
'''


def main():
    cache = tempfile.mkdtemp(prefix="probe_columns_cache_")
    forms = {"literal": ("4", "3", ""), "constants (today)": ("P_GAIN", "P_DS", "# one line more"),
             "named columns": ("PRM.gain", "PRM.radius", "# two\n# lines more")}
    outs = {}
    for label, (gain, ds, pad) in forms.items():
        d = tempfile.mkdtemp(prefix="probe_columns_")
        path = os.path.join(d, "kernel.py")
        with open(path, "w") as fh:
            fh.write(KERNEL.format(gain=gain, ds=ds, pad=pad))
        r = subprocess.run([sys.executable, path, cache], capture_output=True, text=True,
                           timeout=300)
        tic = sorted(f for _, _, fs in os.walk(cache) for f in fs if f.endswith(".tic"))
        outs[label] = r.stdout.strip().splitlines()[-1] if r.returncode == 0 else r.stderr[-200:]
        print(f"{label:18s} prm[{gain}]: result {outs[label]}; kernel files in the cache: {len(tic)}")
    print("results identical:", len(set(outs.values())) == 1)
    v = PRM.view(np.zeros((2, PRM.width)))
    v.gain = 5.0
    print("view: gain column of a (2, 14) array set by name ->", v.gain.tolist())
    try:
        PRM.pack(gain=1.0)
    except ValueError as exc:
        print("pack with columns missing:", str(exc)[:90], "...")


if __name__ == "__main__":
    main()
