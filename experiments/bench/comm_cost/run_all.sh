#!/bin/sh
# Before/after: BEFORE and AFTER are two source trees (main and this branch); each case runs
# in each tree in turn, the rows appended to results.jsonl (run from the repository root).
# Usage: sh experiments/bench/comm_cost/run_all.sh BEFORE_TREE AFTER_TREE
set -e
here=$(cd "$(dirname "$0")" && pwd)
out="$here/results.jsonl"
py=${PYTHON:-python}
for args in "comm 100 --steps 10000" "comm 10000 --steps 40 --rounds 5" \
            "sampled 10000 --steps 50 --rounds 5" "sampled 100000 --steps 10 --rounds 5"; do
  for pair in "before:$1" "after:$2"; do
    tag=${pair%%:*}; tree=${pair#*:}
    (cd "$tree" && TI_OFFLINE_CACHE_FILE_PATH=${TI_CACHE_PREFIX:-/tmp/ticache}-$tag \
      PYTHONPATH="$tree" $py "$here/run.py" $args --tag "$tag" 2>/dev/null) >> "$out"
  done
done
