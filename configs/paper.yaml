# The 5-agent example of section 5 of Song, Shi, Xing & Zhang (2022), completed as docs/model.md
# ("What the paper leaves out") fixes what the paper leaves out. "Sec. 5" = stated in the paper;
# "default" = the project's choice for a value the paper does not give (docs/model.md).
model:
  r: 5.6956                 # (1): A[4,4] = A[5,5] = -r, B = r I (Sec. 2.1)
target:
  p0: [0.0, 0.0]            # default
  v0: [0.5, 0.2]            # default
  a0: [0.0, 0.0]            # default; the target (2) has no input: a_T decays as e^(-r t)
leader:
  p0: [-3.0, 2.0]           # default
  v0: [0.0, 0.0]            # default
  a0: [0.0, 0.0]            # default
followers:
  count: 4                  # Sec. 5: one leader and four followers
  p0:                       # default
    - [4.0, 1.0]
    - [-2.0, -4.0]
    - [1.0, 4.5]
    - [-4.5, -1.5]
  v0: [0.0, 0.0]            # default
  a0: [0.0, 0.0]            # default
topology:
  kind: ring                # default: Fig. 1 is not available; followers form the ring 1-2-3-4-1
  pinned: [1]               # default: only follower 1 hears the leader (a_10 = 1)
observers:
  target:                   # observer (9)
    alpha: paper            # Sec. 5: alpha_p = alpha_v = alpha_a = i for follower i
    beta: paper             # Sec. 5: beta = i
  leader:                   # observer (16), with -r (docs/model.md erratum 2)
    gamma: paper            # Sec. 5: gamma = 0.5 i
    kappa: paper            # Sec. 5: kappa = 0.5 i
    printed_plus_r: false   # docs/model.md erratum 2: the printed +r is wrong; true only to demonstrate it
  init: zero                # default: observer states start at 0
controller:
  l: 2.0                    # Sec. 5: desired distance to the target
  theta0: 0.6283185307179586  # Sec. 5: pi/5 (36 deg), the leader's slot angle (18)
  k1: 2.0                   # Sec. 5
  k2: 3.0                   # Sec. 5
  k3: 5.0                   # Sec. 5 (C of Theorem 4.1 is Hurwitz)
  sigma: 1.0                # default: sigma_i = 1 for every agent (21)
integration:
  # auto picks the implicit scheme here: explicit Euler's chattering band at dt = 1e-3 is
  # about 3e-2 (estimated and measured), above settle_tol, so explicit settling times would be
  # the integrator's. The implicit scheme has no band and reproduces the paper's Figs. 2-4
  # (experiments/paper/). Explicit Euler needs dt = 1e-4 for the same figures
  # (--set integration.scheme=explicit --set integration.dt=1e-4; it then warns that its band,
  # about 3e-3, is within 10x of the tolerance). docs/model.md, "The discrete schemes".
  scheme: auto
  backend: taichi
  dt: 1.0e-3                # default step
  t_final: 30.0             # default: horizon 30 s
  record_interval: 10       # record every 10 steps (0.01 s)
metrics:                    # docs/model.md, "Metrics"
  settle_tol: 1.0e-2        # default: observer error tolerance of the settling times
  min_dwell: auto           # a settling time counts if it then holds for 10 % of t_final (3 s)
  formation_distance_tol: 0.05    # m
  formation_angle_tol_deg: 1.0    # deg
output:
  dir: out/paper
  observer_components: true  # also the paper's Figs. 3-4 per level and axis (p, v, a; x, y), per follower
