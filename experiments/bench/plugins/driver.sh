#!/usr/bin/env bash
# Interleaved A/B of the plug-in change: BASE and NEW trees, one process per case and side.
#   driver.sh BASE_TREE NEW_TREE OUT_DIR [REPEATS]
# speed: each case REPEATS times per side, alternating sides; compile: each instance once per
# side from an empty offline cache. Writes OUT_DIR/speed.txt, compile.txt and load.txt.
set -u
base=$1; new=$2; out=$3; reps=${4:-3}
here=$(cd "$(dirname "$0")" && pwd)
py=${PYTHON:-python}
mkdir -p "$out"
speed_cases="paper5 ring1000 ring100000 ring100000ps ens1024 proximity proximity:ps communication
             target_input rotation leader_feedforward observer_components implicit implicit:proximity"
run() {  # side tree mode case [reps]
  (cd "$2" && PYTHONPATH="$2" TI_OFFLINE_CACHE_FILE_PATH="$out/cache_$1" \
     "$py" "$here/ab.py" "$3" "$4" ${5:-} 2>/dev/null | tail -1 | sed "s/^/$1 /")
}
uptime >> "$out/load.txt"
for c in $speed_cases disturbance; do  # warm the offline caches (not timed)
  run base "$base" speed "$c" 1 > /dev/null; run new "$new" speed "$c" 1 > /dev/null
done
for r in $(seq "$reps"); do
  for c in $speed_cases; do
    run base "$base" speed "$c" 3 >> "$out/speed.txt"
    run new "$new" speed "$c" 3 >> "$out/speed.txt"
  done
  run new "$new" speed disturbance 3 >> "$out/speed.txt"
  uptime >> "$out/load.txt"
done
for c in paper5 proximity proximity:ps communication rotation implicit implicit:proximity; do
  for side in base new; do
    tree=$base; [ "$side" = new ] && tree=$new
    rm -rf "$out/cache_fresh"
    (cd "$tree" && PYTHONPATH="$tree" TI_OFFLINE_CACHE_FILE_PATH="$out/cache_fresh" \
       "$py" "$here/ab.py" compile "$c" 2>/dev/null | tail -1 | sed "s/^/$side /") >> "$out/compile.txt"
  done
done
uptime >> "$out/load.txt"
