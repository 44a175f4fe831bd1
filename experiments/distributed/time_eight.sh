#!/usr/bin/env bash
# Time the eight-case sweep in this process and with --workers 2 (and --workers 1 with ONE=1),
# alternating, ROUNDS times; then check that the rows are the same (wall times aside).
# Usage (from the repository root): experiments/distributed/time_eight.sh [ROUNDS] > timings.txt
set -euo pipefail
rounds=${1:-2}
exp=experiments/distributed/eight.yaml
run() {  # label, extra options
  local t0 t1
  t0=$(date +%s.%N)
  /usr/bin/time -o /tmp/ti_time.$$ -f "cpu_s=%U+%S" ti-encircle sweep "$exp" --out "out/distributed/eight_$1" --force --quiet --no-figures "${@:2}" >/dev/null
  t1=$(date +%s.%N)
  printf '%s %s wall_s=%.1f %s load="%s"\n' "$(date -u +%H:%M:%S)" "$1" "$(echo "$t1 - $t0" | bc)" "$(cat /tmp/ti_time.$$)" \
    "$(uptime | sed 's/.*load average: //')"
}
for r in $(seq "$rounds"); do
  run inprocess
  run workers2 --workers 2
  if [ "${ONE:-0}" = 1 ]; then run workers1 --workers 1; fi
done
python experiments/distributed/same_rows.py out/distributed/eight_inprocess out/distributed/eight_workers2
if [ "${ONE:-0}" = 1 ]; then
  python experiments/distributed/same_rows.py out/distributed/eight_inprocess out/distributed/eight_workers1
fi
