# The recorded study of issue #11 item 4: collisions, closest approach, settling and formation
# error against M, with l = 2 m against {slot_spacing: 4 vehicle.radius}, with and without
# avoidance (docs/collisions.md). Implicit scheme (auto at dt = 1e-2), observers started up to 5 m
# off the truth (seeded), uniform gains as experiments/scaling_small.yaml.
#
#   ti-encircle sweep experiments/collisions/study.yaml --out out/collisions_study
#
# Cut for time (2-core machine; it ran in 73 s): M up to 300 (not 1,000: its four cases are
# study_1000.yaml, 12 min), t_final 40 s, dt = 1e-2 (proximity is measured at every 10 ms step;
# study_dt.yaml reruns M = 100 at dt = 1e-3). The full version: set followers.count below to
# [4, 20, 100, 300, 1000] and integration.dt to 1.0e-3, and run the same command.
description: collisions against M, l = 2 m vs slot spacing 0.4 m, with and without avoidance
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
  followers.count: [4, 20, 100, 300]
  controller.l: [2.0, {slot_spacing: 0.4}]
  safety: [null, {radius: 0.35, gain: 20.0, damping: 60.0}]
output:
  dir: out/collisions_study
