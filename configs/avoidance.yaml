# Collision avoidance: 60 followers, the leader and the target packed into a 3 m x 3 m box reach
# the ring without a single collision (docs/collisions.md, "What avoidance does").
#
#   ti-encircle run configs/avoidance.yaml
#
# What it shows: the crowded start of docs/collisions.md (a jittered 8 x 8 lattice 0.4 m apart,
# every pair at least 0.21 m apart at t = 0, the target at rest in the middle) with the `vehicle`
# section (every agent a disk of radius 0.1 m: two agents closer than 0.2 m have collided) and the
# `safety` section (a bounded, damped repulsion added to the control (21) of every agent within
# 0.5 m of another agent or of the target). Slots 0.8 m apart along the ring (l = 61 x 0.8 / 2 pi
# = 7.77 m) leave room for the 0.5 m safety disks on the ring.
#
# Expected outcome (measured): no collision at any of the 60,000 steps (summary `collisions`:
# steps 0, closest approach about 0.216 m, agent 19 and the target, against the 0.2 m of a
# contact); the leader observer settles at about 23 s and the formation at about 37 s, every
# agent within 1e-4 m of the ring at 60 s. The target observer reads "settled at 0 s": the
# observers start at zero, which is the resting target's exact state. Without avoidance
# (`--set safety=null`) the same start collides from 0.5 s on (about 2,700 steps in collision,
# closest 1 mm) although the ring then forms sooner (23 s). The margin is thin (closest approach
# 16 mm above contact): the agents arrive on the ring out of angular order and pass each other
# there; neighbouring settings (d_s 0.6 m, slots 0.6 m) collide late (docs/collisions.md).
#
# Run time: `ti-encircle run` took 28.5 s of wall time (compile 3.8 s, run 9.1 s, the rest start-up
# and figures; 12 s of CPU) on a 2-core machine shared with other jobs (load average 5.5):
# 60,000 implicit steps of 61 agents, the proximity grid at every step.
model:
  r: 5.6956
target:                     # at rest in the middle of the crowd; it repels too (avoid_target)
  p0: [0.0, 0.0]
  v0: [0.0, 0.0]
  a0: [0.0, 0.0]
leader:
  p0: [0.245, -1.388]
followers:
  count: 60
  p0:                       # the lattice of ti_encircle.scenarios.crowded_start, to 1 mm
    [
    [0.586, 0.966], [-1.437, -1.400], [0.157, 0.590], [1.397, -0.237],
    [0.952, -0.166], [-0.165, -0.191], [0.574, -0.970], [-0.956, 0.584],
    [1.374, 0.986], [-0.560, 0.153], [-1.004, -0.181], [0.606, 1.414],
    [-0.169, 0.169], [0.575, 0.635], [1.037, -1.037], [1.050, 0.964],
    [-0.968, -0.995], [-0.189, 1.373], [0.587, -1.399], [-0.986, 1.366],
    [0.559, -0.233], [-1.444, 1.437], [1.024, 0.605], [0.159, 0.152],
    [-0.171, 1.039], [-1.035, 1.013], [1.364, -1.371], [-1.442, -0.560],
    [0.153, -0.630], [0.999, 0.235], [-0.243, -1.437], [-0.600, 1.358],
    [-0.990, -1.447], [-0.636, 0.994], [-0.606, 0.581], [-0.635, -1.357],
    [1.041, -0.580], [1.016, -1.422], [-0.195, -1.002], [1.384, -0.648],
    [-1.007, -0.635], [-1.434, -0.150], [-0.160, -0.628], [-1.372, 1.043],
    [1.385, 1.363], [1.416, 0.619], [0.579, 0.223], [1.397, -1.022],
    [0.982, 1.414], [0.585, -0.603], [1.372, 0.182], [-1.044, 0.210],
    [-0.552, -1.030], [0.185, -0.991], [0.226, 0.954], [-1.383, -0.999],
    [-0.583, -0.630], [-0.645, -0.247], [0.181, -0.218], [-1.424, 0.648]
    ]
topology:
  kind: ring
  pinned: [1]
observers:                  # the paper's gains (alpha_i = beta_i = i, gamma_i = kappa_i = 0.5 i)
  target: {alpha: paper, beta: paper}
  leader: {gamma: paper, kappa: paper}
  init: zero
controller:
  l: {slot_spacing: 0.8}    # ring radius N d / (2 pi) = 7.77 m: slots 0.8 m apart, more than d_s
  theta0: 0.6283185307179586
  k1: 2.0
  k2: 3.0
  k3: 5.0
  sigma: 1.0                # below r x safety.max_accel, so the push is not cancelled by the
                            # sliding mode (docs/collisions.md, "What it costs the paper's claims")
vehicle:
  radius: 0.1               # m: a contact is two agents closer than 0.2 m
safety:
  radius: 0.5               # d_s, m: the push starts inside 0.5 m
  gain: 20.0                # k, m/s^2: the push at contact (and its cap, max_accel, by default)
  damping: 60.0             # c, 1/s: damps the pair's relative velocity along their line
  # hold_integral: true (default): the integral of (20) is held while an agent is pushed
  # avoid_target: true (default): the target repels too
integration:
  scheme: implicit          # explicit Euler's chattering band at dt = 1e-3 would exceed settle_tol
  dt: 1.0e-3
  t_final: 60.0             # the formation settles at about 37 s; the dwell is 6 s
  record_interval: 50
metrics:
  settle_tol: 1.0e-2
  formation_distance_tol: 0.05
output:
  dir: out/avoidance
