# pinning.yaml with one observer offset shared by all followers (observers.init.shared): they
# start in consensus with each other, and all of the error is their common offset from the truth,
# the error that must come in through the pinned followers.
#
#   ti-encircle sweep experiments/pinning/shared.yaml --out experiments/pinning/shared
#
# The same scenario as experiments/scaling/scaling.yaml (implicit scheme at dt = 1e-2, uniform
# observer gains, kappa = 20, observers 10 m off the truth); k followers evenly spaced in
# follower order (for the ring and the path, evenly spaced along the graph).
description: pinning.yaml with one shared initial observer offset
base:
  config: ../../configs/paper.yaml
  overrides:
    followers.count: 500
    followers.p0: null
    followers.init: {distribution: uniform_box, box: [[-5, 5], [-5, 5]], seed: 0}
    topology.pinned: {evenly_spaced: 1}
    observers.target.alpha: 1.0
    observers.target.beta: 1.0
    observers.leader.gamma: 1.0
    observers.leader.kappa: 20.0
    observers.init: {error: 10.0, seed: 0, shared: true}   # the seed is set per repeat, below
    integration.scheme: implicit
    integration.dt: 1.0e-2
    integration.t_final: 60.0
    integration.record_interval: 10
axes:
  topology.pinned.evenly_spaced: [1, 2, 5, 10, 25, 50, 100, 250, 500]
  topology.kind: [ring, path, watts_strogatz, random_geometric]
repeat:                # three draws of the shared offset per case
  seeds: [1, 2, 3]
  keys: [observers.init.seed]
output:
  dir: out/pinning_shared
