# @package _global_
# protocol=published, Case 2 (deep_sprl/experiments/swimmer_2d_experiment.py).
case:
  initial:
    covariance: [[0.01, 0.0], [0.0, 0.01]]  # INITIAL_VARIANCE = diag(0.1², 0.1²)
  target:
    covariance: [[1.6e-5, 0.0], [0.0, 1.6e-5]]  # TARGET_VARIANCES["narrow"] = diag((4e-3)²)
  goal_gan:
    n_rollout: 200  # GG_FIT_RATE[SAC]
