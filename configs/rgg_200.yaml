# A larger example: 200 followers on a random geometric graph, 8 followers pinned (evenly spaced).
# Followers start uniformly in a 40 m x 40 m box; gains are uniform (1.0), not the paper's
# alpha_i = i rule, which gives follower 200 a gain 200 times follower 1's (docs/model.md: "a large
# swarm gets gains up to M"). Observer states start 10 m (at most) from the truth. About 30 s of run time
# on a 2-core machine (the implicit observer sweeps).
model:
  r: 5.6956
target:
  p0: [0.0, 0.0]
  v0: [0.5, 0.2]
leader:
  p0: [-3.0, 2.0]
followers:
  count: 200
  init:
    distribution: uniform_box
    box: [[-20.0, 20.0], [-20.0, 20.0]]
    seed: 1
topology:
  kind: random_geometric
  params: {radius: 0.15, seed: 3}   # unit-square positions; connected for this seed
  pinned: {evenly_spaced: 8}
observers:
  target: {alpha: 1.0, beta: 1.0}
  leader: {gamma: 1.0, kappa: 1.0}
  init: {error: 10.0, seed: 2}
controller:
  l: 20.0                   # a ring large enough for 201 agents (about 0.6 m between slots)
  theta0: 0.6283185307179586
  k1: 2.0
  k2: 3.0
  k3: 5.0
  sigma: 1.0
integration:
  scheme: implicit          # at this size explicit Euler's chattering band would decide the
                            # observers' accuracy, not the control law (docs/model.md, "The chattering band")
  dt: 1.0e-3
  t_final: 30.0             # the leader observer settles only after about 11 s (docs/model.md)
  record_interval: 20
metrics:
  settle_tol: 1.0e-2
output:
  dir: out/rgg_200
