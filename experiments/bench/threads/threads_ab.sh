#!/bin/bash
# per-step launches at M = 100,000, 1 and 2 threads (TI_CPU_MAX_NUM_THREADS), interleaved: BASE = the package tree
# before this change (commit 52ccd88, `git archive 52ccd88 ti_encircle | tar -x -C $BASE`), NEW = this tree
for round in 1 2; do
for tree in base new; do for t in 1 2; do
  if [ $tree = base ]; then P=$BASE; else P=$NEW; fi
  echo "round $round load $(cut -d' ' -f1 /proc/loadavg) $tree threads=$t $(TI_CPU_MAX_NUM_THREADS=$t PYTHONPATH=$P python experiments/bench/threads/probe_per_step.py 100000 per_step 50 3)"
done; done; done
