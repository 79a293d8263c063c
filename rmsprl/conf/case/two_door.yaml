# Case 1: the two-door grid with a wide target (supplement Tables 1–3 and B.1).
name: two_door
gamma: 0.98
initial:
  _target_: rmsprl.distributions.GaussianContextDistribution.from_covariance
  mean: [0.0, 0.0]
  covariance: [[0.25, 0.0], [0.0, 0.25]]
target:
  _target_: rmsprl.distributions.GaussianContextDistribution.from_covariance
  mean: [2.0, 2.0]
  covariance: [[1.0, 0.0], [0.0, 1.0]]
# The reward-machine-context map F; null takes the env's, the supplement's (SPEC §3).
# To try another: {"0,1": [0], "0,0": [], ...}, one entry per RM transition (on the command
# line: case.mapping={0-1:[0],0-0:[],...}); `python -m rmsprl.app.check_mapping` checks a map.
mapping: null
self_paced:
  epsilon: 0.05
  k_offset: 70
  k_alpha: 10
  sigma_lb: [0.004, 0.004]
  kl_lb: 8000
  zeta:
    rm_sprl: 0.96
    intermediate_sprl: 1.2
    spdl: 1.2
goal_gan:
  noise: 0.1
  n_rollout: 100
  p_success: 0.3
alp_gmm:
  p_rand: 0.2
  n_rollout: 200
  buffer_size: 1000
sac:
  buffer_size: 150000
  batch_size: 64
  learning_starts: 500
  train_freq: 5
  learning_rate: 3.0e-4  # SB3's default
  net_arch: [64, 64]
  activation_fn: torch.nn.Tanh
  # learner=batched_sac: 64 x 64 networks train faster with their seeds batched (vmap, in
  # lanes of 10: a group of 10 in one call, bench/seed_group.py)
  seed_axis: vmap
eval_episodes: 100
budgets:
  paper:  # the published runs: 350 iterations of 16384 steps (15 seeds)
    n_step: 16384
    iterations: 350
    eval_every: 5
  long:  # a few hours in the background on 2 cores (issue 10's comparison: 4 methods x 3 seeds)
    n_step: 4096
    iterations: 120
    eval_every: 5
    k_offset: 15
    k_alpha: 5
    max_episode_steps: 400
    ent_coef: auto_0.1
    learning_starts: 500
  quick:  # a demo of about five minutes in which the curriculum visibly moves
    n_step: 2048
    iterations: 60
    eval_every: 5
    k_offset: 5
    k_alpha: 3
    # Short iterations need episodes that end and a learner that finds the first rewards
    # early: SAC's entropy coefficient starts at 0.1 (instead of 1.0, which makes it learn to
    # wander safely for the first ~100k steps) and episodes are capped at 400 steps.
    max_episode_steps: 400
    ent_coef: auto_0.1
    learning_starts: 500
