# An ensemble: 256 copies of the paper scenario, each started from its own observer errors and
# follower positions, advanced together in one kernel launch (README: the `ensemble` key).
#
#   ti-encircle run configs/ensemble.yaml
#
# What it shows: the fixed-time property over a spread of starts. Every member shares the graph
# and gains and draws, from `ensemble.seed`, an initial observer error of magnitude log-uniform in
# [0.01, 10] m (one magnitude per member, a direction per follower, level and observer) and moves
# each follower up to 1 m from its p0. `summary.json` holds every member's settling times and
# final errors and their aggregates (settled fraction, mean, min, max, 5/50/95 % quantiles,
# fraction converged, the worst member); the figures show the median and the min-max band over
# the members and histograms of the settling times beside the bounds T1max (11) and T2max (17).
# A larger spread of errors: experiments/fixed_time/ (1,024 members, 1e-2 to 1e4 m).
#
# Expected outcome (measured): every member's observers settle (fraction converged 1.0): the
# target observer at 0.3 s (median; 95 % by 1.8 s, all by 2.5 s, far inside T1max = 37.8 s), the
# leader observer at 11.0 s in every member (it is set by the leader's own transient, not by the
# initial error; T2max = 75.6 s); every member's formation settles, at 19.6 s (median; all by
# 24.1 s); worst final distance error 3.5e-4 m (member 149). The summary has no formation
# settling time per member; the test (tests/test_configs_examples.py) computes it from the
# recorded agents.
#
# Run time: 79 s of wall time, 55 s of it the run (32 s of CPU), measured on a 2-core machine
# shared with other jobs (load average 6.6): 256 members x 40,000 implicit steps of 5 agents,
# parallel over the members. On a quiet machine expect well under a minute
# (experiments/fixed_time/ ran 1,024 members of 30 s in 34 s).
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
  init: zero                  # each member's start is set by ensemble.perturb below
controller:
  l: 2.0
  theta0: 0.6283185307179586
  k1: 2.0
  k2: 3.0
  k3: 5.0
  sigma: 1.0
ensemble:
  size: 256                   # members B
  seed: 7                     # every member's draws follow from it
  perturb:
    observer_error: [0.01, 10.0]   # m: magnitude drawn log-uniformly per member
    follower_offset: 1.0           # m: each follower moved uniformly within this disk of its p0
integration:
  scheme: auto                # picks implicit: explicit Euler's band at dt = 1e-3 is above settle_tol / 10
  dt: 1.0e-3
  t_final: 40.0
  record_interval: 50
metrics:
  settle_tol: 1.0e-2
  formation_distance_tol: 0.05
  formation_angle_tol_deg: 1.0
output:
  dir: out/ensemble
