# How the observers' settling time grows with the number of followers M (4 to 1,000) on four
# graphs, with the leader heard by one follower or by round(sqrt(M)) evenly spaced followers.
#
#   ti-encircle sweep experiments/scaling/scaling.yaml --out experiments/scaling/results
#
# Choices (experiments/scaling/README.md says why):
# - the implicit scheme at dt = 1e-2: explicit Euler's chattering band grows with the graph and
#   would decide the settling times here (docs/model.md, "The discrete schemes"); dt_check.yaml halves dt on the
#   hardest cases;
# - uniform observer gains (alpha = beta = gamma = 1, kappa = 20): the paper's alpha_i = i rule
#   would make larger swarms faster for that reason alone, and kappa must dominate the leader's
#   input r*u0 (about 11);
# - random graphs with seed 1 (seed 0's random geometric graph of 8 followers is disconnected);
# - observers start 10 m off the truth in random directions (five seeds per case): started at 0 the followers begin in
#   consensus and the settling time would not depend on the graph at all.
description: observer settling time against M, four graphs, one pinned follower and sqrt(M)
base:
  config: ../../configs/paper.yaml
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
  followers.count: [4, 8, 16, 32, 64, 128, 256, 512, 1000]
repeat:                # five draws of the initial observer errors per case
  seeds: [1, 2, 3, 4, 5]
  keys: [observers.init.seed]
output:
  dir: out/scaling
