# A well-defined subset of experiments/scaling/scaling.yaml for the --workers 2 rerun on this shared
# 2-core machine: the same base, graphs, pinnings and seeds, M = 4 ... 128 only (240 of the 360
# cases; the full study's M = 1000 cases alone took 420 of its 664 s in process, and the machine
# was loaded by other users: experiments/distributed/README.md).
#
#   ti-encircle sweep experiments/distributed/scaling/scaling_subset.yaml --workers 2 \
#       --out experiments/distributed/scaling/results --no-figures
#
description: scaling.yaml with M = 4 ... 128 (a subset for the --workers 2 rerun)
base:
  config: ../../../configs/paper.yaml
  overrides:
    followers.p0: null
    followers.init: {distribution: uniform_box, box: [[-5, 5], [-5, 5]], seed: 0}
    observers.target.alpha: 1.0
    observers.target.beta: 1.0
    observers.leader.gamma: 1.0
    observers.leader.kappa: 20.0
    observers.init: {error: 10.0, seed: 0}   # the seed is set per repeat, below
    integration.scheme: implicit
    integration.dt: 1.0e-2
    integration.t_final: 40.0
    integration.record_interval: 10
axes:
  topology:            # default generator parameters (compare --help), the random graphs with seed 1
    - {kind: ring}
    - {kind: path}
    - {kind: watts_strogatz, params: {seed: 1}}     # k = 4, p = 0.1
    - {kind: random_geometric, params: {seed: 1}}   # radius 1.5 sqrt(2 ln M / (pi M)), connected
  topology.pinned: [[1], {evenly_spaced: sqrt}]
  followers.count: [4, 8, 16, 32, 64, 128]
repeat:                # five draws of the initial observer errors per case
  seeds: [1, 2, 3, 4, 5]
  keys: [observers.init.seed]
output:
  dir: out/distributed/scaling_subset
