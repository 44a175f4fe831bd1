# Eight cases of about 3 s each (the paper scenario's gains and explicit Euler at dt = 1e-4, 180 s,
# on a ring of 16 followers, eight draws of the initial positions): the same sweep in this
# process and on a LocalCluster of two worker processes, side by side (README.md here).
#
#   ti-encircle sweep experiments/distributed/eight.yaml --out out/eight_inproc --force
#   ti-encircle sweep experiments/distributed/eight.yaml --out out/eight_workers2 --force --workers 2
description: eight ~3 s cases for timing an executor against the in-process run
base:
  config: ../../configs/paper.yaml
  overrides:
    followers.count: 16
    followers.p0: null
    followers.init: {distribution: uniform_box, box: [[-5, 5], [-5, 5]], seed: 0}
    integration.t_final: 180.0
    integration.record_interval: 100
cases:
  - {followers.init.seed: 1}
  - {followers.init.seed: 2}
  - {followers.init.seed: 3}
  - {followers.init.seed: 4}
  - {followers.init.seed: 5}
  - {followers.init.seed: 6}
  - {followers.init.seed: 7}
  - {followers.init.seed: 8}
output:
  dir: out/distributed/eight
