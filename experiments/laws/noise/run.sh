#!/usr/bin/env bash
# The own-state noise sweep of the law study (issue 30): every agent measures its own p, v, a
# with Gaussian noise of std s (m, m/s, m/s^2 alike; vehicle.state_noise), s = 0.01, 0.03, 0.1,
# redrawn per seed (compare --laws --seeds offsets vehicle.state_noise.seed), beside s = 0 (the
# law study's points themselves, run again here). M = 4 (paper), 50 seeds, and M = 100 on the
# ring, 20 seeds, explicit Euler at dt = 1e-4 s. The noise is drawn once a step, so its intensity
# is s^2 dt: the integrator check runs M = 4 at dt/10 with s sqrt(10) (the same intensity), every
# law, 3 seeds, at the largest s. Run from the repository root:
#   bash experiments/laws/noise/run.sh   (one process; about 20 min on one core)
set -euo pipefail
OUT=${OUT:-experiments/laws/noise}
TIE=${TIE:-ti-encircle}
STDS=${STDS:-0 0.01 0.03 0.1}
source "$(dirname "$0")/../points.sh"  # LAWS, COMMON, M4, M100 (the law study's)
noise() {  # s = 0: no section (the key refuses an all-zero std)
  if [ "$1" = "0" ]; then echo "integration.dt=1e-4"; else echo "vehicle={state_noise: {std: $1, seed: 0}}"; fi
}
# POINTS: which to run (default all): m4 m100_ring check
POINTS=${POINTS:-m4 m100_ring check}
has() { case " $POINTS " in *" $1 "*) return 0;; esac; return 1; }
if has m4; then for s in $STDS; do
  time $TIE compare --laws "$LAWS" "${M4[@]}" --set "$(noise "$s")" --seeds 50 \
      --out "$OUT/m4_std$s"
done; fi
if has m100_ring; then for s in $STDS; do
  time $TIE compare --laws "$LAWS" "${M100[@]}" --topologies ring --set "$(noise "$s")" \
      --seeds "${K100:-20}" --out "$OUT/m100_ring_std$s"
done; fi
has check || exit 0
LAST=${STDS##* }
FINE=$(python3 -c "print(f'{$LAST * 10 ** 0.5:.6g}')")
time $TIE compare --laws "$LAWS" "${M4[@]}" --set "$(noise "$FINE")" --seeds 3 \
    --set integration.dt=1e-5 --set integration.record_interval=100 \
    --out "$OUT/check_dt/m4_std$LAST"
