#!/bin/bash
# Issue 18's recorded runs of the roofline, the thread scaling, the implicit sweeps, f32's speed
# and the ring rows of the first bench table of experiments/bench/README.md, in that order
# (about 10 minutes here).
# From the repository root, the machine otherwise idle: sh experiments/bench/roofline/quiet_run.sh
# Log: experiments/bench/roofline/quiet_run.txt (the load before each part).
set -u
PY=${PY:-python}
TI=${TI:-ti-encircle}
R=experiments/bench/roofline
log() { echo "== $(date -u +%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg): $*"; }
{
log start
lscpu | grep -E 'Model name|^CPU\(s\)|Thread|Core|Socket|L1d|L2|L3|Hypervisor'
for t in 1 2; do
  log "roofline, $t thread(s)"
  $PY $R/roofline.py --threads $t --out $R/threads$t.json
done
log "roofline, 1 thread, second round"
$PY $R/roofline.py --threads 1 --out $R/threads1_round2.json
log "roofline, 2 threads, second round"
$PY $R/roofline.py --threads 2 --out $R/threads2_round2.json
log "lanes against one agent per iteration"
$PY $R/lanes.py --threads 1
$PY $R/lanes.py --threads 2
log "implicit sweeps"
$PY experiments/bench/implicit/per_sweep.py --sizes 1000,100000 --out experiments/bench/implicit/per_sweep.json
log "f32 against f64, engine"
$PY experiments/precision/speed.py 1000 2000 fused_loop
$PY experiments/precision/speed.py 100000 50 per_step
log "bench, ring rows of the README's first table"
$TI bench --large --topologies ring --repeat 3 --out experiments/bench/large_ring
log end
} 2>&1 | tee $R/quiet_run.txt
