# The 5-agent example of section 5 of Song, Shi, Xing & Zhang (2022), completed as ../shared/NOTES.md
# ("the paper scenario") fixes what the paper leaves out. "Sec. 5" = stated in the paper;
# "NOTES" = the project's default for a value the paper does not give.
model:
  r: 5.6956                 # (1): A[4,4] = A[5,5] = -r, B = r I (Sec. 2.1)
target:
  p0: [0.0, 0.0]            # NOTES
  v0: [0.5, 0.2]            # NOTES
  a0: [0.0, 0.0]            # NOTES; the target (2) has no input: a_T decays as e^(-r t)
leader:
  p0: [-3.0, 2.0]           # NOTES
  v0: [0.0, 0.0]            # NOTES
  a0: [0.0, 0.0]            # NOTES
followers:
  count: 4                  # Sec. 5: one leader and four followers
  p0:                       # NOTES
    - [4.0, 1.0]
    - [-2.0, -4.0]
    - [1.0, 4.5]
    - [-4.5, -1.5]
  v0: [0.0, 0.0]            # NOTES
  a0: [0.0, 0.0]            # NOTES
topology:
  kind: ring                # NOTES: Fig. 1 is not available; followers form the ring 1-2-3-4-1
  pinned: [1]               # NOTES: only follower 1 hears the leader (a_10 = 1)
observers:
  target:                   # observer (9)
    alpha: paper            # Sec. 5: alpha_p = alpha_v = alpha_a = i for follower i
    beta: paper             # Sec. 5: beta = i
  leader:                   # observer (16), with -r (NOTES erratum 2)
    gamma: paper            # Sec. 5: gamma = 0.5 i
    kappa: paper            # Sec. 5: kappa = 0.5 i
    printed_plus_r: false   # NOTES erratum 2: the printed +r is wrong; true only to demonstrate it
  init: zero                # NOTES: observer states start at 0
controller:
  l: 2.0                    # Sec. 5: desired distance to the target
  theta0: 0.6283185307179586  # Sec. 5: pi/5 (36 deg), the leader's slot angle (18)
  k1: 2.0                   # Sec. 5
  k2: 3.0                   # Sec. 5
  k3: 5.0                   # Sec. 5 (C of Theorem 4.1 is Hurwitz)
  sigma: 1.0                # NOTES: sigma_i = 1 for every agent (21)
integration:
  scheme: explicit          # explicit Euler, all derivatives from step k (NOTES "Numerics")
  backend: taichi
  dt: 1.0e-4                # NOTES: the target observer reaches < 1e-2 only with dt <= 1e-4
  t_final: 30.0             # NOTES: horizon 30 s
  record_interval: 100      # record every 100 steps (0.01 s)
metrics:
  settle_tol: 1.0e-2
output:
  dir: out/paper
