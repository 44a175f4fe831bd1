# The rerun after the per-step launch change (step_plain.py), on the quiet machine: the
# thread-sensitive cases of quiet_run.sh. Log: quiet_run_2.txt.
set -e
# (run from the repository root with ti-encircle on PATH)

echo "start $(date -u +%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg)"
ti-encircle bench --peer numba --threads 1 --launch per_step --sizes 100000 --members 0 --repeat 3 --agent-steps 1e7 --out experiments/bench/threads/t1
ti-encircle bench --peer numba --threads 2 --launch per_step --sizes 100000 --members 0 --repeat 3 --agent-steps 1e7 --out experiments/bench/threads/t2
ti-encircle bench --peer numba --sizes 100000,1000000 --members 0 --launch per_step --repeat 3 --agent-steps 5e6 --out experiments/bench/peer_large
ti-encircle bench --peer numba --sizes 10000 --members 0 --launch per_step --repeat 3 --agent-steps 5e6 --out experiments/bench/launch/per_step
echo "end $(date -u +%H:%M:%S) load $(cut -d' ' -f1-3 /proc/loadavg)"
