"""Markdown tables of the roofline runs: ``python experiments/bench/roofline/tables.py A.json B.json``
(the 1-thread and the 2-thread run of one round)."""

import json
import sys


def main():
    one, two = (json.load(open(p)) for p in sys.argv[1:3])
    print(f"Copy bandwidth (NumPy, one thread): {one['copy_bandwidth_gb_s']:.1f} GB/s (1-thread run), "
          f"{two['copy_bandwidth_gb_s']:.1f} GB/s (2-thread run); load {one['load_1min_start']:.2f} / "
          f"{two['load_1min_start']:.2f} at the starts.\n")
    for m in one["sizes"]:
        a, b = one["sizes"][m], two["sizes"][m]
        print(f"M = {int(m):,} (floor {b['floor_ns_per_agent_step']:.1f} ns per agent-step in the 2-thread run; "
              f"layouts bit-identical: {b['layouts_bit_identical']}; load {a['load_1min']:.2f} / {b['load_1min']:.2f})\n")
        print("| kernel | 1 thread ns/agent-step | 2 threads ns/agent-step | 2 / 1 threads | 2 threads / floor | 2 threads GB/s | CPU/wall (2 threads) |")
        print("|---|---:|---:|---:|---:|---:|---:|")
        for name, r1 in a["kernels"].items():
            r2 = b["kernels"][name]
            gb = f"{r2['gb_s']:.1f}" if "gb_s" in r2 else "–"
            print(f"| {name} | {r1['ns_per_agent_step']:.1f} | {r2['ns_per_agent_step']:.1f} | "
                  f"{r1['ns_per_agent_step'] / r2['ns_per_agent_step']:.2f}x | {r2['over_floor']:.2f} | {gb} | "
                  f"{r2['cpu_over_wall']:.2f} |")
        print()


if __name__ == "__main__":
    main()
