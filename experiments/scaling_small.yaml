# A small scaling study: the observers' settling time against the number of followers M on a
# ring and a path, the leader heard by follower 1 only. Every case ends in an encirclement (both
# observers and the formation settled; tests/test_examples.py checks it).
#
#   ti-encircle sweep experiments/scaling_small.yaml --out out/scaling_small
#
# integration.scheme is auto (from the base): at dt = 1e-2 explicit Euler's chattering band would
# be far above the tolerance, so every case runs the implicit (backward Euler) scheme
# (docs/model.md, "Choosing the scheme"). Uniform observer gains (the paper's grow with the
# follower number i, which would make larger swarms faster for that reason alone), with the leader
# observer's kappa = 20 above the leader's largest input r*|u_0| (about 12.3): with a smaller kappa
# the leader observer (16) settles only once the leader has. The observers start up to 5 m off
# the truth (seeded), so that the graph has something to do.
description: settling time against M on ring and path, implicit scheme, uniform gains
base:
  config: ../configs/paper.yaml         # relative to this file
  overrides:
    followers.p0: null                  # the paper's 4 explicit positions do not fit every M ...
    followers.init: {distribution: uniform_box, box: [[-5, 5], [-5, 5]], seed: 0}   # ... a seeded box does
    topology.pinned: [1]
    observers.target.alpha: 1.0
    observers.target.beta: 1.0
    observers.leader.gamma: 1.0
    observers.leader.kappa: 20.0
    observers.init: {error: 5.0, seed: 1}
    integration.dt: 1.0e-2
    integration.t_final: 40.0
    integration.record_interval: 5
axes:
  topology.kind: [ring, path]
  followers.count: [4, 8, 16, 32]
output:
  dir: out/scaling_small
