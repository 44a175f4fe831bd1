#!/usr/bin/env sh
# Issue 31, item 2, on a quiet machine (1-minute load average below 1, nothing else running):
# the bench's Numba peer against the independent reference peer (and the engine, launch auto),
# then `ti-encircle bench --peer numba` on the same cases. Run from the repository root with
# ti_encircle importable and Numba installed; the log goes to experiments/bench/peer_check/run.txt.
set -e
D=experiments/bench/peer_check
PY=${PYTHON:-python}
{
echo "start $(date -u +%FT%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg)"
"$PY" "$D/threshold.py"
"$PY" "$D/compare.py" --with-engine --repeat 3 --out "$D/quiet"
# the bench's own table, the same scenarios: 200 steps of each ring, 1 s of 1,024 paper members
for m in 1000 100000 1000000; do
  "$PY" -m ti_encircle.cli bench --peer numba --sizes "$m" --members 0 --repeat 3 \
    --agent-steps "$((200 * (m + 1)))" --out "$D/bench/ring_$m"
done
"$PY" -m ti_encircle.cli bench --peer numba --sizes 4 --members 1024 --repeat 3 \
  --agent-steps 51200000 --out "$D/bench/members_1024"
echo "end $(date -u +%FT%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg)"
} 2>&1 | tee "$D/run.txt"
