# A large swarm: 10,000 followers and the leader encircle the target on a ring of radius 398 m,
# slots 0.25 m apart.
#
#   ti-encircle run configs/swarm_10k.yaml
#
# What it shows: the engine at scale on one ordinary CPU. The followers start in a seeded
# 100 m x 100 m box around the target and fly out to their slots; they talk over a small-world
# graph (Watts-Strogatz, k = 4, p = 0.1, seed 1: 20,000 edges) and one in ten hears the leader
# (`pinned: {evenly_spaced: 1000}`), so the distributed observers (9) and (16) carry the target's
# and the leader's states across the graph. From Python,
# `simulate("configs/swarm_10k.yaml").plot(snapshots=[0, 5, 25], density=True)` also draws every
# agent at those times and a density view of where the followers went.
#
# Choices, each for run time or for what the example shows:
# - the implicit scheme at dt = 1e-2: explicit Euler's chattering band on this graph would be
#   estimated at 0.66 m at dt = 1e-3 (`validate --set integration.scheme=auto` says so); the implicit
#   scheme has none (docs/model.md, "The discrete schemes");
# - uniform observer gains (alpha = beta = gamma = 1, kappa = 20): the paper's alpha_i = i rule
#   would give follower 10,000 a gain 10,000 times follower 1's;
# - observers start at zero (the paper's choice), all followers in consensus with each other;
#   started 10 m off the truth in random directions the first seconds cost many more solver
#   sweeps (several minutes in all);
# - controller.l as {slot_spacing: 0.25}: slots more than two vehicle radii (0.2 m) apart; the
#   default l = 2 m would put 10,001 slots 1.3 mm apart (and `validate` warns);
# - faster formation gains k1, k2, k3 = 3, 6.5, 4.5 (error poles -1, -1.5, -2; the paper's
#   2, 3, 5 have a slow pair -0.3 +- 0.6i): the followers fly about 400 m to their slots, and in
#   a trial with the paper's gains the formation reached its tolerance only at 43.8 s;
# - the leader starts on its slot, moving with the target, so its own input (which the leader
#   observer's kappa must dominate) stays small.
#
# Expected outcome (measured): the target observer settles at 0.5 s, the leader observer at 5.0 s,
# the formation (every agent within 0.05 m of the ring and 1 deg of its slot) at 13.4 s; at
# 25 s both observers are exact (the implicit scheme) and the final distance error is 4e-7 m.
# The model is idealised: the followers fly about 400 m in some 10 s (peak |u| = 145 m/s^2) and
# pass through each other on the way (closest approach 1.4 mm at 7.2 s; there is no `vehicle`
# or `safety` section, see configs/avoidance.yaml).
#
# Run time: `ti-encircle run` took 119 s of wall time (compile 1.6 s, run 83 s, the rest start-up
# and figures; 58 s of CPU) on a 2-core machine shared with other jobs (load average 5-6.7):
# 2,500 implicit steps of 10,001 agents, 2.0 solver sweeps per step on average.
model:
  r: 5.6956
target:
  p0: [0.0, 0.0]
  v0: [0.5, 0.2]
leader:
  p0: [322.0, 234.0]          # about on its slot: l (cos theta0, sin theta0) = (321.9, 233.9)
  v0: [0.5, 0.2]              # the target's velocity
followers:
  count: 10000
  init: {distribution: uniform_box, box: [[-50.0, 50.0], [-50.0, 50.0]], seed: 1}
topology:
  kind: watts_strogatz
  params: {seed: 1}           # k = 4, p = 0.1 (the generator's defaults)
  pinned: {evenly_spaced: 1000}
observers:
  target: {alpha: 1.0, beta: 1.0}
  leader: {gamma: 1.0, kappa: 20.0}
  init: zero
controller:
  l: {slot_spacing: 0.25}     # l = 10,001 x 0.25 / (2 pi) = 397.9 m
  theta0: 0.6283185307179586
  k1: 3.0
  k2: 6.5
  k3: 4.5
  sigma: 1.0
integration:
  scheme: implicit
  dt: 1.0e-2
  t_final: 25.0
  record_interval: 10
metrics:
  settle_tol: 1.0e-2
  formation_distance_tol: 0.05
  formation_angle_tol_deg: 1.0
output:
  dir: out/swarm_10k
