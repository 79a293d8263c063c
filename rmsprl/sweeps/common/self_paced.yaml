# @package _global_
# The self-paced grid of supplement B.1 that every case shares; each case's file adds its
# K_OFFSET and ζ values. The values are overrides of the teacher (and runner), so they win over
# the case's numbers and over the `quick` budget's K_OFFSET and K_α.
hydra:
  sweeper:
    params:
      teacher.k_alpha: 0,5,10         # K_α
      runner.n_step: 8192,16384       # n_STEP
      teacher.kl_lb: 8000,10000       # D_KL-LB
      teacher.epsilon: 0.05,0.1       # ε
