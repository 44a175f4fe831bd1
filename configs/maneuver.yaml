# A maneuvering target: the paper's five agents encircle a target that flies a circle of 20 m
# radius at 1 m/s (docs/maneuver.md).
#
#   ti-encircle run configs/maneuver.yaml
#
# What it shows: the paper scenario (configs/paper.yaml) with an input u_T(t) on the target (2)
# (`target.input`: here `circle`; also `constant`, `sinusoid`, `piecewise`). The target starts
# on its circle (v0 = V along the heading, a0 = V^2 / R towards the centre; `validate` prints these
# values when they are missing) and turns through about 115 degrees in 40 s. The observers (9) and
# (16) and the controller (21) follow it as long as their sign gains dominate the input: with
# sup|u_T| = V^2/R sqrt(1 + (V / (r R))^2) = 0.050 m/s^2 the margins beta_a,min / (r sup|u_T|) of
# (9) and sigma / (r sup|u_T|) of (21) are about 3.5, and that of the leader observer (16), whose
# kappa = 0.5 i is half of beta, about 1.75 (docs/maneuver.md, section 2; `validate` warns where a
# margin is below 1). A radius of 5 m (margin 0.9) makes the observers lose the target.
#
# Expected outcome (measured): the target observer settles at about 0.8 s, the leader observer at
# about 11 s, the formation (distance within 0.05 m and slot angles within 1 deg of the ring that
# moves with the target) at about 20 s; final distance error about 2e-4 m.
#
# Run time: `ti-encircle run` took 26 s of wall time (compile 3.1 s, run 0.4 s, the rest start-up
# and figures; 6 s of CPU) on a 2-core machine shared with other jobs (load average 5.5-5.8):
# 40,000 implicit steps of 5 agents.
model:
  r: 5.6956
target:
  p0: [0.0, 0.0]
  v0: [1.0, 0.0]              # m/s: speed V along the heading (+x)
  a0: [0.0, 0.05]             # m/s^2: V^2 / R towards the centre (on the left for ccw)
  input:
    circle: {speed: 1.0, radius: 20.0, direction: ccw}   # m/s, m; centre at (0, 20)
leader:
  p0: [-3.0, 2.0]
followers:
  count: 4
  p0:
    - [4.0, 1.0]
    - [-2.0, -4.0]
    - [1.0, 4.5]
    - [-4.5, -1.5]
topology:
  kind: ring
  pinned: [1]
observers:                    # the paper's gains (section 5)
  target: {alpha: paper, beta: paper}
  leader: {gamma: paper, kappa: paper}
  init: zero
controller:
  l: 2.0
  theta0: 0.6283185307179586
  k1: 2.0
  k2: 3.0
  k3: 5.0
  sigma: 1.0
integration:
  scheme: auto                # picks implicit: explicit Euler's band at dt = 1e-3 is above settle_tol / 10
  dt: 1.0e-3
  t_final: 40.0
  record_interval: 10
metrics:
  settle_tol: 1.0e-2
  formation_distance_tol: 0.05
  formation_angle_tol_deg: 1.0
output:
  dir: out/maneuver
