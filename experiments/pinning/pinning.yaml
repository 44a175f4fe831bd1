# Settling time against the number of followers that hear the leader, 500 followers, four graphs.
#
#   ti-encircle sweep experiments/pinning/pinning.yaml --out experiments/pinning/results
#
# The same scenario as experiments/scaling/scaling.yaml (implicit scheme at dt = 1e-2, uniform
# observer gains, kappa = 20, observers 10 m off the truth); k followers evenly spaced in
# follower order (for the ring and the path, evenly spaced along the graph).
description: observer settling time against the number of pinned followers, M = 500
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
    observers.init: {error: 10.0, seed: 0}   # the seed is set per repeat, below
    integration.scheme: implicit
    integration.dt: 1.0e-2
    integration.t_final: 40.0
    integration.record_interval: 10
axes:
  topology.pinned.evenly_spaced: [1, 2, 5, 10, 25, 50, 100, 250, 500]
  topology.kind: [ring, path, watts_strogatz, random_geometric]
repeat:                # five draws of the initial observer errors per case
  seeds: [1, 2, 3, 4, 5]
  keys: [observers.init.seed]
output:
  dir: out/pinning
