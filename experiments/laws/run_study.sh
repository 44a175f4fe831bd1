#!/usr/bin/env bash
# The recorded law study (issue 30): song2022, linear, aranda2021 over 50 seeds per point,
# explicit Euler at dt = 1e-4 s for every law (one scheme, so that the rows differ by the law);
# then song2022 at dt/10 = 1e-5 s on the first 3 seeds of each M, the integrator check.
# Run from the repository root: bash experiments/laws/run_study.sh  (one process, ~14 min;
# K100=50 for 50 seeds at M = 100, ~35 min)
set -euo pipefail
OUT=${OUT:-experiments/laws}
TIE=${TIE:-ti-encircle}
source "$(dirname "$0")/points.sh"  # LAWS, COMMON, M4, M100
DT10=(--set integration.dt=1e-5 --set integration.record_interval=100)
DT10_100=(--set integration.dt=1e-5 --set integration.record_interval=1000)

if [ -z "${SKIP_M4:-}" ]; then
time $TIE compare --laws "$LAWS" "${M4[@]}" --seeds 50 --out "$OUT/m4_ring"
time $TIE compare --laws song2022 "${M4[@]}" --seeds 3 "${DT10[@]}" --out "$OUT/check_dt/m4_ring"
fi
time $TIE compare --laws "$LAWS" "${M100[@]}" --topologies ring --seeds "${K100:-20}" --out "$OUT/m100_ring"
time $TIE compare --laws "$LAWS" "${M100[@]}" --topologies watts_strogatz:k=4,p=0.1 --seeds "${K100:-20}" --out "$OUT/m100_ws"
time $TIE compare --laws song2022 "${M100[@]}" --topologies ring --seeds 3 "${DT10_100[@]}" \
    --out "$OUT/check_dt/m100_ring"
