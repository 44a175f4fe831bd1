# The law study's points, sourced by run_study.sh and mismatch/run.sh (bash arrays of
# `ti-encircle compare` arguments): the laws, the explicit scheme at dt = 1e-4 s, M = 4 and M = 100.
LAWS=song2022,linear,aranda2021
COMMON=(--set integration.scheme=explicit --set integration.dt=1e-4
        --set integration.record_interval=10 --set 'observers.init={error: 5, seed: 0}'
        --quiet)
# M = 4: the paper's scenario (configs/paper.yaml: its gains, ring, follower 1 pinned, 30 s);
# the start is redrawn: followers in the seeded box [-5, 5]^2, observers 5 m off the truth.
M4=("${COMMON[@]}")
# M = 100: uniform observer gains (the paper's alpha_i = i would make the swarm stiff), kappa = 2
# (the paper's largest; kappa = 20 puts song2022's explicit band at 0.07 > settle_tol at this
# dt), l = 10 m, followers in the seeded box [-20, 20]^2, 10 followers pinned evenly, 20 s,
# recorded every 10 ms (the closest approach is searched on every sample: at every 1 ms it costs
# 14 s a run at M = 100, README); 20 seeds a graph (the compute budget; README).
M100=(--followers 100 --pinned evenly_spaced:10 "${COMMON[@]}"
      --set 'observers.target={alpha: 1, beta: 1}' --set 'observers.leader={gamma: 1, kappa: 2}'
      --set controller.l=10 --set integration.t_final=20 --set integration.record_interval=100
      --set 'followers.init={distribution: uniform_box, box: [[-20, 20], [-20, 20]], seed: 0}')
