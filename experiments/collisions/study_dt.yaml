# The dt check of the collisions study (issue #11 item 4): its M = 100 cases at dt = 1e-3 (ten
# times finer than study.yaml, samples still every 0.1 s), to see whether a finding depends on
# the step (results in study_dt/, experiments/collisions/README.md). About 40 s.
#
#   ti-encircle sweep experiments/collisions/study_dt.yaml --out out/collisions_study_dt
description: collisions at M = 100 and dt = 1e-3, l = 2 m vs slot spacing 0.4 m, with and without avoidance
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
    observers.init: {error: 5.0, seed: 1}
    vehicle.radius: 0.1
    integration.dt: 1.0e-3
    integration.t_final: 40.0
    integration.record_interval: 100
    output.observer_components: false
axes:
  followers.count: [100]
  controller.l: [2.0, {slot_spacing: 0.4}]
  safety: [null, {radius: 0.35, gain: 20.0, damping: 60.0}]
output:
  dir: out/collisions_study_dt
