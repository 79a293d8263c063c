# @package _global_
# The GoalGAN grid of supplement B.1 (the same for every case).
hydra:
  sweeper:
    params:
      teacher.noise: 0.05,0.1         # δ_NOISE
      teacher.n_rollout: 50,100       # n_ROLLOUT
      teacher.p_success: 0.2,0.3      # p_SUCCESS
