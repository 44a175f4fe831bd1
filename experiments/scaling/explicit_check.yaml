# What explicit Euler would report for scaling.yaml: a ring of 64 followers pinned once (initial
# observer errors of seed 1), the implicit scheme at dt = 1e-2 against explicit Euler at 1e-4
# and 1e-5.
#
# This file demonstrates a failure: its two explicit cases do not settle (the leader observer's
# chattering band stays above the tolerance; they run with a warning saying so). Only the implicit
# case ends in an encirclement.
#
#   ti-encircle sweep experiments/scaling/explicit_check.yaml --out experiments/scaling/explicit_check
description: implicit at dt = 1e-2 against explicit Euler at 1e-4 and 1e-5, ring of 64 pinned once
base:
  config: ../../configs/paper.yaml
  overrides:
    followers.count: 64
    followers.p0: null
    followers.init: {distribution: uniform_box, box: [[-5, 5], [-5, 5]], seed: 0}
    topology.kind: ring
    topology.pinned: [1]
    observers.target.alpha: 1.0
    observers.target.beta: 1.0
    observers.leader.gamma: 1.0
    observers.leader.kappa: 20.0
    observers.init: {error: 10.0, seed: 1}
    integration.t_final: 40.0
cases:
  - {integration.scheme: implicit, integration.dt: 1.0e-2, integration.record_interval: 10}
  - {integration.scheme: explicit, integration.dt: 1.0e-4, integration.record_interval: 1000}
  - {integration.scheme: explicit, integration.dt: 1.0e-5, integration.record_interval: 10000}
output:
  dir: out/explicit_check
