# @package _global_
# The ALP-GMM grid of supplement B.1 (the same for every case).
hydra:
  sweeper:
    params:
      teacher.p_rand: 0.2,0.3         # p_RAND
      teacher.n_rollout: 100,200      # n_ROLLOUT
      teacher.buffer_size: 1000,2000  # s_BUFFER
