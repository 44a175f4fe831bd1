#!/usr/bin/env bash
# The mismatch sweep of the law study (issue 30): every agent's true r drawn as
# r_i = r (1 + spread x_i), x_i uniform on [-1, 1] (vehicle.r; the laws and observers keep the
# nominal r), spread 0, 0.3, 0.6, 0.9, redrawn per seed by compare --laws --seeds (member s flies
# fleet s). The points of experiments/laws/run_study.sh otherwise: M = 4 (paper) 50 seeds,
# M = 100 ring 20 seeds, explicit Euler at dt = 1e-4 s; then every law at dt/10 on 3 seeds at the
# two largest spreads (every law), the integrator check. Run from the repository root:
#   bash experiments/laws/mismatch/run.sh        (one process; about 35 min on one core)
set -euo pipefail
OUT=${OUT:-experiments/laws/mismatch}
TIE=${TIE:-ti-encircle}
SPREADS=${SPREADS:-0 0.3 0.6 0.9}
source "$(dirname "$0")/../points.sh"  # LAWS, COMMON, M4, M100 (the law study's)
mismatch() { echo "vehicle={r: {distribution: uniform, spread: $1, seed: 0}}"; }
[ -n "${CHECKS_ONLY:-}" ] && SPREADS=""  # CHECKS_ONLY=1: the dt/10 checks alone
for s in $SPREADS; do
  time $TIE compare --laws "$LAWS" "${M4[@]}" --set "$(mismatch "$s")" --seeds 50 \
      --out "$OUT/m4_spread$s"
done
for s in $SPREADS; do
  time $TIE compare --laws "$LAWS" "${M100[@]}" --topologies ring --set "$(mismatch "$s")" \
      --seeds "${K100:-20}" --out "$OUT/m100_ring_spread$s"
done
# the integrator check: every law at dt/10 = 1e-5 s on seeds 0-2 at the two largest spreads
for s in ${CHECK_SPREADS:-0.6 0.9}; do
  time $TIE compare --laws "$LAWS" "${M4[@]}" --set "$(mismatch "$s")" --seeds 3 \
      --set integration.dt=1e-5 --set integration.record_interval=100 \
      --out "$OUT/check_dt/m4_spread$s"
  time $TIE compare --laws "$LAWS" "${M100[@]}" --topologies ring --set "$(mismatch "$s")" \
      --seeds 3 --set integration.dt=1e-5 --set integration.record_interval=1000 \
      --out "$OUT/check_dt/m100_ring_spread$s"
done
