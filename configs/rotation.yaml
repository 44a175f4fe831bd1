# A rotating encirclement: the paper's ring of five agents turns about the moving target at
# 0.15 rad/s, almost one full turn in 40 s (docs/maneuver.md, section 3).
#
#   ti-encircle run configs/rotation.yaml
#
# What it shows: `controller.omega` turns every slot, theta_i(t) = theta_i + omega t, and the
# controller (21) adds the feed-forward of the turning offset. The leader's own input then
# carries the rotation's omega^2 l sqrt(omega^2 + r^2) = 0.26 m/s^2 of feed-forward, which the
# leader observer (16) must dominate: with the paper's kappa = 0.5 i its margin is about 1.95
# (docs/maneuver.md, 3.4: omega must stay below about 0.209 rad/s with these gains; at 0.25 rad/s
# the leader observer and the formation never settle). Its figures include `slot_angles` (each
# agent's angle about the target against its turning slot).
#
# Expected outcome (measured): the target observer settles at about 0.45 s, the leader observer
# at about 11.4 s, the formation (distance within 0.05 m and slot angles within 1 deg of the
# turning slots) at about 19 s; at 40 s the leader sits at 36 + 0.15 x 40 rad = 19.8 deg (mod
# 360), final distance error about 2e-4 m.
#
# Run time: `ti-encircle run` took 31 s of wall time (compile 4.4 s, run 0.5 s, the rest start-up
# and figures; 7 s of CPU) on a 2-core machine shared with other jobs (load average 5.8-6.0):
# 40,000 implicit steps of 5 agents.
model:
  r: 5.6956
target:
  p0: [0.0, 0.0]
  v0: [0.5, 0.2]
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
  theta0: 0.6283185307179586  # pi/5: the leader's slot angle at t = 0
  omega: 0.15                 # rad/s, counter-clockwise (negative: clockwise)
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
  dir: out/rotation
