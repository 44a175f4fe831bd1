# A small scaling study: the observers' settling time against the number of followers M on a
# ring and a path, the leader heard by follower 1 only.
#
#   ti-encircle sweep experiments/scaling_small.yaml --out out/scaling_small
#
# The implicit (backward Euler) scheme at dt = 1e-2, not explicit Euler: explicit Euler's
# chattering band grows with the graph and would decide the settling times at scale (NOTES.md,
# "Numerics"). Uniform observer gains of 1 (the paper's gains grow with the follower number i,
# which would make larger swarms faster for that reason alone). Note: with kappa = 1 the leader
# observer (16) does not settle within 5 s on any of these graphs (kappa must dominate the
# leader's input r*u0, about 11; see tests/test_compare.py), so its settling time reads 'never'.
description: settling time against M on ring and path, implicit scheme, uniform gains 1
base:
  config: ../configs/paper.yaml         # relative to this file
  overrides:
    followers.p0: null                  # the paper's 4 explicit positions do not fit every M ...
    followers.init: {distribution: uniform_box, box: [[-5, 5], [-5, 5]], seed: 0}   # ... a seeded box does
    topology.pinned: [1]
    observers.target.alpha: 1.0
    observers.target.beta: 1.0
    observers.leader.gamma: 1.0
    observers.leader.kappa: 1.0
    integration.scheme: implicit
    integration.dt: 1.0e-2
    integration.t_final: 5.0
    integration.record_interval: 1
axes:
  topology.kind: [ring, path]
  followers.count: [4, 8, 16, 32]
output:
  dir: out/scaling_small
