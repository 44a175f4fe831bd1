# scaling.yaml with one observer offset shared by all followers (observers.init.shared), the
# leader heard by follower 1 only: the followers start in consensus with each other, and all of
# the error is their common offset from the truth. Ring and random geometric graph.
#
#   ti-encircle sweep experiments/scaling/shared.yaml --out experiments/scaling/shared
description: scaling.yaml with one shared initial observer offset, one pinned follower
base:
  config: ../../configs/paper.yaml
  overrides:
    followers.p0: null
    followers.init: {distribution: uniform_box, box: [[-5, 5], [-5, 5]], seed: 0}
    observers.target.alpha: 1.0
    observers.target.beta: 1.0
    observers.leader.gamma: 1.0
    observers.leader.kappa: 20.0
    observers.init: {error: 10.0, seed: 0, shared: true}   # the seed is set per repeat, below
    integration.scheme: implicit
    integration.dt: 1.0e-2
    integration.t_final: 60.0
    topology.pinned: [1]
    integration.record_interval: 10
axes:
  topology:            # default generator parameters (compare --help), the random graphs with seed 1
    - {kind: ring}
    - {kind: random_geometric, params: {seed: 1}}   # radius 1.5 sqrt(2 ln M / (pi M)), connected
  followers.count: [4, 8, 16, 32, 64, 128, 256, 512, 1000]
repeat:                # three draws of the shared offset per case
  seeds: [1, 2, 3]
  keys: [observers.init.seed]
output:
  dir: out/scaling_shared
