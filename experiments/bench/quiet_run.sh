#!/bin/sh
# The recorded benchmarks of issue 18, run from the repository root on a quiet machine.
# BASE: a checkout of the code before this change (main), for the 5-agent A/B; BASE_CACHE: an
# offline cache its kernels are already in (else they compile first, minutes).
# Writes experiments/bench/{peer_small,peer_large,threads/t1,threads/t2}/ and prints the A/B.
set -e
: "${BASE:?set BASE to a checkout of main}"
PY=${PY:-python}
TI=${TI:-ti-encircle}
echo "start $(date -u +%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg)"
# 1. the 5-agent paper scenario, 100,000 steps, against main, alternating trees (median of 5 each)
for r in 1 2 3; do
  TI_OFFLINE_CACHE_FILE_PATH=${BASE_CACHE:-$HOME/.cache/taichi/ticache} PYTHONPATH=$BASE $PY experiments/bench/double_buffer/ab.py speed main 5
  $PY experiments/bench/double_buffer/ab.py speed branch 5
  echo "  load $(cut -d' ' -f1 /proc/loadavg)"
done
# 2. the engine against the Numba peer
$TI bench --peer numba --sizes 4,1000 --members 1024 --repeat 5 --agent-steps 5e6 --out experiments/bench/peer_small
$TI bench --peer numba --sizes 100000,1000000 --members 0 --launch per_step --repeat 3 --agent-steps 5e6 --out experiments/bench/peer_large
# 3. 1 against 2 threads, per-step launches at 10^5 (the engine and the peer)
$TI bench --peer numba --threads 1 --launch per_step --sizes 100000 --members 0 --repeat 3 --agent-steps 1e7 --out experiments/bench/threads/t1
$TI bench --peer numba --threads 2 --launch per_step --sizes 100000 --members 0 --repeat 3 --agent-steps 1e7 --out experiments/bench/threads/t2
# 4. (if time) where per-step launches start to pay: fused loop at 10^4 and 10^5, per-step at 10^4
$TI bench --peer numba --sizes 10000,100000 --members 0 --launch fused_loop --repeat 3 --agent-steps 5e6 --out experiments/bench/launch/fused_loop
$TI bench --peer numba --sizes 10000 --members 0 --launch per_step --repeat 3 --agent-steps 5e6 --out experiments/bench/launch/per_step
echo "end $(date -u +%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg)"
