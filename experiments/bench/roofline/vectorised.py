"""Does Taichi's CPU code generation vectorise the roofline kernels? (issue 18, item 2)

Run from the repository root: ``python experiments/bench/roofline/vectorised.py`` (compiles the
kernels of ``kernels.py`` afresh, no offline cache, with Taichi's ``print_kernel_llvm_ir_optimized``
on, writes the IR to ``ir/`` under a temporary folder and prints, per kernel, how many LLVM
instructions work on vectors of doubles or floats (``<N x double>``, ``<N x float>``), how
many scalar arithmetic instructions there are, and the vector types used). Small arrays: only
the code matters.
"""

import contextlib
import glob
import os
import re
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def main():
    import numpy as np
    import taichi as ti

    from ti_encircle.backends.taichi.taichi_frontend import install

    tmp = tempfile.mkdtemp()
    install()
    ti.init(arch=ti.cpu, default_fp=ti.f64, default_ip=ti.i32, fast_math=False,
            make_cpu_multithreading_loop=False, offline_cache=False, log_level=ti.ERROR,
            print_kernel_llvm_ir_optimized=True, debug=False)
    import kernels as K
    import roofline as R

    pb, buf = R.problem(200)
    n = pb.n_agents
    src, dst = buf.state_a, buf.state_b
    src_s = np.ascontiguousarray(src.transpose(0, 2, 1))
    dst_s = np.zeros_like(src_s)
    rest = buf.args(src, dst, buf.target_a, buf.target_b)[4:] + (buf.man, buf.rec_comp)
    runs = {
        "k_stream_rows": lambda: K.k_stream_rows(src[0], dst[0], 1.0),
        "k_stream_soa": lambda: K.k_stream_soa(src_s[0], dst_s[0], 1.0),
        "k_step_layout (rows)": lambda: K.k_step_layout(src, dst, buf.target_a, buf.target_b, *rest, False),
        "k_step_layout (struct-of-arrays)": lambda: K.k_step_layout(src_s, dst_s, buf.target_a, buf.target_b, *rest, True),
    }
    os.chdir(tmp)  # Taichi writes the IR files into the working directory
    for name, fn in runs.items():
        before = set(glob.glob("*.ll"))
        with contextlib.redirect_stdout(open(os.devnull, "w")):
            fn()
            ti.sync()
        new = sorted(set(glob.glob("*.ll")) - before)
        text = "".join(Path(f).read_text() for f in new)
        vec = len(re.findall(r"= (?:f(?:add|sub|mul|div)|fcmp|select|load|store)[^\n]*<\d+ x (?:double|float)>", text))
        vec += len(re.findall(r"store <\d+ x (?:double|float)>", text))
        scal = len(re.findall(r"= f(?:add|sub|mul|div) (?:double|float) ", text))
        widths = {}
        for w in re.findall(r"<(\d+ x (?:double|float))>", text):
            widths[w] = widths.get(w, 0) + 1
        print(f"{name:34s} IR files {len(new)}  vector fp instructions {vec}  scalar fadd/fsub/fmul/fdiv {scal}"
              f"  vector types used: {widths or 'none'}")
    print("IR in", tmp)


if __name__ == "__main__":
    main()
