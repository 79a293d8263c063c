# Case 2: the customised Swimmer with a narrow target (supplement Tables 1–3 and B.1).
name: swimmer
gamma: 0.99
initial:
  _target_: rmsprl.distributions.GaussianContextDistribution.from_covariance
  mean: [0.0, 1.0]
  covariance: [[0.1, 0.0], [0.0, 0.1]]
target:
  _target_: rmsprl.distributions.GaussianContextDistribution.from_covariance
  mean: [-0.6, 1.6]
  covariance: [[1.6e-7, 0.0], [0.0, 1.6e-7]]
# The reward-machine-context map F; null takes the env's, the supplement's (SPEC §3).
mapping: null
self_paced:
  epsilon: 0.1
  k_offset: 10
  k_alpha: 5
  sigma_lb: [0.004, 0.004]
  kl_lb: 8000
  zeta:
    rm_sprl: 1.0
    intermediate_sprl: 4.0
    spdl: 4.0
goal_gan:
  noise: 0.1
  n_rollout: 100
  p_success: 0.3
alp_gmm:
  p_rand: 0.3
  n_rollout: 200
  buffer_size: 1000
sac:
  buffer_size: 500000
  batch_size: 256
  learning_starts: 10000
  train_freq: 8
  learning_rate: 1.0e-3
  net_arch: [256, 256]
  activation_fn: torch.nn.ReLU
eval_episodes: 10
budgets:
  paper:  # the published runs: 200 iterations of 16384 steps (10 seeds)
    n_step: 16384
    iterations: 200
    eval_every: 5
  long:  # a few hours in the background on 2 cores for a handful of runs
    n_step: 4096
    iterations: 60
    eval_every: 5
    k_offset: 10
    k_alpha: 5
    max_episode_steps: 1000
    ent_coef: auto
    learning_starts: 1000
  quick:  # a smoke run of a few minutes: it checks the pipeline, it does not learn the task
    n_step: 2048
    iterations: 6
    eval_every: 3
    k_offset: 2
    k_alpha: 1
    max_episode_steps: 1000
    ent_coef: auto
    learning_starts: 1000
