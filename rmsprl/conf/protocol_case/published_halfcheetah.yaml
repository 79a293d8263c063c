# @package _global_
# protocol=published, Case 3 (deep_sprl/experiments/half_cheetah_3d_experiment.py).
case:
  initial:
    mean: [0.5, 2.0, 4.0]  # INITIAL_MEAN; the variance diag(0.5²) is the supplement's
  target:
    # TARGET_VARIANCES["narrow"] = diag((4e-3)²); the run scripts set TARGET_TYPE narrow
    covariance: [[1.6e-5, 0.0, 0.0], [0.0, 1.6e-5, 0.0], [0.0, 0.0, 1.6e-5]]
  goal_gan:
    n_rollout: 200  # GG_FIT_RATE[SAC]
