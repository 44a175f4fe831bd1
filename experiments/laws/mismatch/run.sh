#!/usr/bin/env bash
# The mismatch sweep of the law study (issue 30): every agent's true r drawn as
# r_i = r (1 + spread x_i), x_i uniform on [-1, 1] (vehicle.r; the laws and observers keep the
# nominal r), spread 0, 0.3, 0.6, 0.9, redrawn per seed by compare --laws --seeds (member s flies
# fleet s). The points of experiments/laws/run_study.sh otherwise: M = 4 (paper) 50 seeds,
# M = 100 ring and Watts-Strogatz 20 seeds each, explicit Euler at dt = 1e-4 s; then every law at dt/10 on 3 seeds at the
# two largest spreads, the integrator check. Run from the repository root:
#   bash experiments/laws/mismatch/run.sh        (one process; about 50 min on one core)
set -euo pipefail
OUT=${OUT:-experiments/laws/mismatch}
TIE=${TIE:-ti-encircle}
SPREADS=${SPREADS:-0 0.3 0.6 0.9}
source "$(dirname "$0")/../points.sh"  # LAWS, COMMON, M4, M100 (the law study's)
mismatch() { echo "vehicle={r: {distribution: uniform, spread: $1, seed: 0}}"; }
# POINTS: which to run (default all): m4 m100_ring m100_ws check
POINTS=${POINTS:-m4 m100_ring m100_ws check}
has() { case " $POINTS " in *" $1 "*) return 0;; esac; return 1; }
if has m4; then for s in $SPREADS; do
  time $TIE compare --laws "$LAWS" "${M4[@]}" --set "$(mismatch "$s")" --seeds 50 \
      --out "$OUT/m4_spread$s"
done; fi
if has m100_ring; then for s in $SPREADS; do
  time $TIE compare --laws "$LAWS" "${M100[@]}" --topologies ring --set "$(mismatch "$s")" \
      --seeds "${K100:-20}" --out "$OUT/m100_ring_spread$s"
done; fi
if has m100_ws; then for s in $SPREADS; do  # Watts-Strogatz k = 4, p = 0.1, redrawn per seed
  time $TIE compare --laws "$LAWS" "${M100[@]}" --topologies watts_strogatz:k=4,p=0.1 \
      --set "$(mismatch "$s")" --seeds "${K100:-20}" --out "$OUT/m100_ws_spread$s"
done; fi
has check || exit 0
# the integrator check: every law at dt/10 = 1e-5 s on seeds 0-2 at the two largest spreads
for s in ${CHECK_SPREADS:-0.6 0.9}; do
  time $TIE compare --laws "$LAWS" "${M4[@]}" --set "$(mismatch "$s")" --seeds 3 \
      --set integration.dt=1e-5 --set integration.record_interval=100 \
      --out "$OUT/check_dt/m4_spread$s"
  time $TIE compare --laws "$LAWS" "${M100[@]}" --topologies ring --set "$(mismatch "$s")" \
      --seeds 3 --set integration.dt=1e-5 --set integration.record_interval=1000 \
      --out "$OUT/check_dt/m100_ring_spread$s"
done
