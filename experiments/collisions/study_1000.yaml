# The M = 1,000 cases of the collisions study (issue #11 item 4), kept apart from study.yaml for
# their cost: the four cases took 12 min on the shared 2-core machine (90 to 383 s each, the
# machine loaded by other jobs), against about 6 min for a recorded study. Same axes and base as
# study.yaml otherwise (results in study_1000/, experiments/collisions/README.md).
#
#   ti-encircle sweep experiments/collisions/study_1000.yaml --out out/collisions_study_1000
description: collisions at M = 1000, l = 2 m vs slot spacing 0.4 m, with and without avoidance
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
    integration.dt: 1.0e-2
    integration.t_final: 40.0
    integration.record_interval: 10
    output.observer_components: false
axes:
  followers.count: [1000]
  controller.l: [2.0, {slot_spacing: 0.4}]
  safety: [null, {radius: 0.35, gain: 20.0, damping: 60.0}]
output:
  dir: out/collisions_study_1000
