"""Where the bench peer's parallel pass starts to pay: serial against prange, by swarm size.

Usage (quiet machine): ``python experiments/bench/peer_check/threshold.py``. Times
``ti_encircle.bench.peer_numba.run_peer`` on rings of M followers (the bench scenario, dt = 1e-4)
with its pass forced serial and forced parallel, interleaved, median of 3, and prints the ratio
and the load; ``PARALLEL_MIN_AGENTS`` (256) should sit where the ratio crosses 1.
"""

from __future__ import annotations

import os
import statistics
import time

from ti_encircle.bench import peer_numba
from ti_encircle.bench.engine import short_problem
from ti_encircle.bench.peer import ring_problem


def timed(pb, threshold: int) -> float:
    peer_numba.PARALLEL_MIN_AGENTS = threshold
    t0 = time.perf_counter()
    peer_numba.run_peer(pb)
    return time.perf_counter() - t0


def main() -> None:
    default = peer_numba.PARALLEL_MIN_AGENTS
    print(f"load {os.getloadavg()[0]:.2f}; PARALLEL_MIN_AGENTS = {default}")
    for m in (32, 64, 128, 256, 512, 1024, 2048, 4096):
        pb = ring_problem(m, 2e6)  # about 2e6 agent-steps (at least 20 steps)
        for thr in (10**9, 1):
            timed(short_problem(pb, 2), thr)  # compiled
        ser, par = [], []
        for _ in range(3):
            ser.append(timed(pb, 10**9))
            par.append(timed(pb, 1))
        s, p = statistics.median(ser), statistics.median(par)
        print(f"M = {m:>5}: serial {s / pb.n_steps * 1e6:8.2f} us/step, parallel "
              f"{p / pb.n_steps * 1e6:8.2f} us/step, serial / parallel {s / p:.2f} "
              f"(load {os.getloadavg()[0]:.2f})", flush=True)
    peer_numba.PARALLEL_MIN_AGENTS = default


if __name__ == "__main__":
    main()
