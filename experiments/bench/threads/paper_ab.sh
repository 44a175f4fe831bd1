# the paper size (M = 4, fused loop, 100,000 steps, median of 3) before (BASE) and after (NEW) this change, interleaved
for round in 1 2; do for tree in base new; do
  if [ $tree = base ]; then P=$BASE; else P=$NEW; fi
  echo "round $round load $(cut -d' ' -f1 /proc/loadavg) $(PYTHONPATH=$P python experiments/bench/threads/paper_ab.py 3 $tree)"
done; done
