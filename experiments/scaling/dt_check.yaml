# Is dt = 1e-2 small enough for scaling.yaml? The same scenario at dt = 1e-2 and 5e-3 on the
# cases with the slowest consensus modes (one pinned follower, 256 and 1,000 followers).
#
#   ti-encircle sweep experiments/scaling/dt_check.yaml --out experiments/scaling/dt_check
description: dt = 1e-2 against 5e-3 on the hardest cases of scaling.yaml
base:
  config: ../../configs/paper.yaml
  overrides:
    followers.p0: null
    followers.init: {distribution: uniform_box, box: [[-5, 5], [-5, 5]], seed: 0}
    topology.pinned: [1]
    observers.target.alpha: 1.0
    observers.target.beta: 1.0
    observers.leader.gamma: 1.0
    observers.leader.kappa: 20.0
    observers.init: {error: 10.0, seed: 1}
    integration.scheme: implicit
    integration.t_final: 40.0
    integration.record_interval: 20
axes:
  topology:
    - {kind: ring}
    - {kind: path}
    - {kind: random_geometric, params: {seed: 1}}
  followers.count: [256, 1000]
  integration.dt: [1.0e-2, 5.0e-3]
output:
  dir: out/dt_check
