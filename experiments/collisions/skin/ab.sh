#!/bin/bash
# Side by side: `ti-encircle bench --collisions` with two checkouts of ti_encircle, alternating,
# two rounds each, in one window (docs/collisions.md, "Cost"). Run from anywhere with the Python
# that has ti_encircle's dependencies:
#
#     bash experiments/collisions/skin/ab.sh REUSE_CHECKOUT BEFORE_CHECKOUT OUT_DIR
#
# writes OUT_DIR/{reuse,before}_{1,2}/collisions.{json,md} (kept here as reuse_1.json, ...).
set -euo pipefail
reuse=$1 before=$2 out=$3
python=${PYTHON:-python3}
for r in 1 2; do
  for v in reuse before; do
    src=$reuse; [ "$v" = before ] && src=$before
    echo "== $v round $r $(date +%T) load $(cut -d' ' -f1 /proc/loadavg)"
    PYTHONPATH=$src "$python" -c "import sys; from ti_encircle.cli import main_exit; \
sys.argv = ['ti-encircle', 'bench', '--collisions', '--sizes', '10000,100000', '--repeat', '5', \
'--out', '$out/${v}_$r']; main_exit()" | grep "^|"
  done
done
echo "end $(date +%T) load $(cut -d' ' -f1 /proc/loadavg)"
