# Imperfect communication: the paper's five agents encircle the target although every received
# value is noisy, 2 ms old, and one packet in five is lost (docs/communication.md).
#
#   ti-encircle run configs/communication.yaml
#
# What it shows: the `communication` section on the paper scenario (configs/paper.yaml):
# Gaussian noise of std 0.01 (m, m/s, m/s^2) on every value a follower receives from a neighbour
# or the leader, a delay of 2 ms (20 steps) on every link, and Bernoulli packet loss with p = 0.2
# (a lost packet leaves the receiver with the last value it got). The summary reports the
# delivered fraction (about 0.80) under `communication`. The observers no longer converge in
# fixed time to zero error but to an ultimate band around the truth (docs/communication.md,
# "The imperfections and what they do to the observers"), so metrics.settle_tol is raised from
# 1e-2 to 5e-2, above that band; the formation tolerances are the paper's.
#
# The scheme: integration.scheme is set to `explicit` because noise, delay, loss and dropout run
# with the explicit scheme only. `auto` is not safe here: it picks explicit with this file's
# settle_tol (explicit Euler's estimated band at dt = 1e-4, 3.1e-3, is below settle_tol / 10),
# but the implicit scheme with the paper's 1e-2, and a run is then refused ("communication:
# noise, delay, packet loss and dropout run with the explicit scheme only") although `validate`
# accepts the file. dt = 1e-4 keeps explicit Euler's own band (about 3e-3) well below the
# tolerance, so the band is the imperfections', not the integrator's.
# Dropout is not shown here: the summary's formation errors still count a dropped follower, so
# such a run does not read as encircled (a trial with follower 3 dropped at 15 s and `reassign:
# true` ended "not on the ring": distance error 0.41 m, slot error 36 deg).
#
# Expected outcome (measured): the observers' errors stay within about 0.02 m over the last
# quarter of the run (the ultimate band); the target observer settles (to 5e-2) at about 0.45 s,
# the leader observer at about 10.7 s, the formation at about 23.4 s; final distance error about
# 0.015 m, slot error about 0.4 deg; delivered fraction 0.800. The scenario has no avoidance:
# followers 1 and 4 pass 0.036 m apart at 3.2 s (0.11 m in configs/paper.yaml); add `vehicle`
# and `safety` sections (configs/avoidance.yaml) to measure and avoid that.
#
# Run time: `ti-encircle run` took 39 s of wall time (compile 8.3 s, run 5.4 s, the rest start-up
# and figures; 9 s of CPU) on a 2-core machine shared with other jobs (load average 6.0-6.6):
# 300,000 explicit steps of 5 agents.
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
  theta0: 0.6283185307179586
  k1: 2.0
  k2: 3.0
  k3: 5.0
  sigma: 1.0
communication:
  noise: {std: 0.01, seed: 1}           # per level: or std: {p: 0.01, v: 0.001, a: 0}
  delay: 0.002                          # s: a whole number of steps (20 x dt)
  loss: {model: bernoulli, p: 0.2, seed: 2}
  # also: loss: {model: gilbert_elliott, p_gb:, p_bg:, loss_good:, loss_bad:}
  #       switching: {kind: proximity, radius:, every:} or {kind: schedule, graphs: [...], dwell:}
  #       dropout: [{follower: 3, t: 15.0}] or {rate: 0.01, seed: 1, reassign: true}
integration:
  scheme: explicit              # required: the communication section runs with explicit only
  dt: 1.0e-4
  t_final: 30.0
  record_interval: 100
metrics:
  settle_tol: 5.0e-2            # above the observers' ultimate band under this noise
  formation_distance_tol: 0.05
  formation_angle_tol_deg: 1.0
output:
  dir: out/communication
