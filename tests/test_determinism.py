"""The same case gives the same bits in any process and in any order (issue 28, item 6).

ARPACK's start vector used to come from a generator whose state lives in the process, so
lambda_min(H) above the dense eigen-solve's size (and with it T1max, T2max and the implicit
scheme's over-relaxation factor) depended on the eigen-solves that ran before it. A case run alone
in a fresh process and the same case run after two others in one process must agree bit for bit.
(The Dask-worker version is in tests/test_distributed.py.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SCRIPT = HERE / "determinism_case.py"


def _run(*counts: int) -> list[dict]:
    env = {**os.environ, "PYTHONPATH": str(HERE.parent) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, str(SCRIPT), *map(str, counts)], capture_output=True,
                         text=True, env=env, timeout=300, check=True)
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def test_a_case_alone_and_after_others_gives_the_same_bits():
    from determinism_case import digest, run_case

    alone = _run(2050)[0]  # a fresh process
    for m in (2100, 2080):  # this process: other eigen-solves first (and whatever ran before)
        run_case(m)
    after = {"count": 2050, **digest(run_case(2050))}
    assert after["lambda_min_H"] == alone["lambda_min_H"]
    assert after["implicit_omega"] == alone["implicit_omega"]
    assert after == alone


def test_the_arpack_start_vector_is_fixed():
    from ti_encircle.topology.matrix import arpack_start_vector

    a, b = arpack_start_vector(50), arpack_start_vector(50)
    assert np.array_equal(a, b) and np.all(a >= 0.5) and np.all(a < 1.5)
