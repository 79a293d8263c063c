case:
  name: two_door
  gamma: 0.98
  initial:
    _target_: rmsprl.distributions.GaussianContextDistribution.from_covariance
    mean:
    - 0.0
    - 0.0
    covariance:
    - - 0.25
      - 0.0
    - - 0.0
      - 0.25
  target:
    _target_: rmsprl.distributions.GaussianContextDistribution.from_covariance
    mean:
    - 2.0
    - 2.0
    covariance:
    - - 1.0
      - 0.0
    - - 0.0
      - 1.0
  mapping: null
  self_paced:
    epsilon: 0.05
    k_offset: 70
    k_alpha: 10
    sigma_lb:
    - 0.004
    - 0.004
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
    learning_rate: 0.0003
    net_arch:
    - 64
    - 64
    activation_fn: torch.nn.Tanh
  eval_episodes: 100
  budgets:
    paper:
      n_step: 16384
      iterations: 350
      eval_every: 5
    long:
      n_step: 4096
      iterations: 120
      eval_every: 5
      k_offset: 15
      k_alpha: 5
      max_episode_steps: 400
      ent_coef: auto_0.1
      learning_starts: 500
    quick:
      n_step: 2048
      iterations: 60
      eval_every: 5
      k_offset: 5
      k_alpha: 3
      max_episode_steps: 400
      ent_coef: auto_0.1
      learning_starts: 500
env:
  _target_: gymnasium.make
  _partial_: true
  id: rmsprl/TwoDoor-v0
  product: true
  max_episode_steps: null
  action_map: rounded
  box:
    x:
    - 10
    - 15
    'y':
    - 15
    - 20
teacher:
  _target_: rmsprl.teachers.SelfPacedTeacher
  _partial_: true
  initial:
    _target_: rmsprl.distributions.GaussianContextDistribution.from_covariance
    mean:
    - 0.0
    - 0.0
    covariance:
    - - 0.25
      - 0.0
    - - 0.0
      - 0.25
  target:
    _target_: rmsprl.distributions.GaussianContextDistribution.from_covariance
    mean:
    - 2.0
    - 2.0
    covariance:
    - - 1.0
      - 0.0
    - - 0.0
      - 1.0
  estimator: episode
  epsilon: 0.05
  zeta: 1.2
  k_alpha: 10
  k_offset: 70
  sigma_lb:
  - 0.004
  - 0.004
  kl_lb: 8000.0
  gamma: 0.98
  optimizer:
    method: trust-constr
    options:
      gtol: 0.0001
      xtol: 1.0e-06
      maxiter: 300
  alpha_performance: abs
  alpha_discount: false
  alpha_max: 100000.0
  alpha_offset: at_k_alpha
  trust_region_kl: old_new
  warmup_episodes: keep
  importance_weights: truncated
runner:
  _target_: rmsprl.seed_group.SeedGroupRunner
  _partial_: true
  n_step: 16384
  iterations: 350
  eval_every: 5
  keep_checkpoints: 2
  progress_bar: false
learner:
  _target_: rmsprl.batched_sac.from_policy_kwargs
  _partial_: true
  _convert_: all
  gamma: 0.98
  learning_rate: 0.0003
  buffer_size: 150000
  batch_size: 64
  learning_starts: 500
  train_freq: 5
  ent_coef: auto
  policy_kwargs:
    net_arch:
    - 64
    - 64
    activation_fn: torch.nn.Tanh
  tau: 0.005
  gradient_steps: 1
  seed_axis: map
mapping:
  _target_: rmsprl.reward_machines.derive.expert_mapping
  _partial_: true
  _convert_: all
  entries: null
evaluation:
  _target_: rmsprl.evaluation.Evaluator
  _partial_: true
  episodes: 100
  seed: 0
  deterministic: false
protocol:
  name: published
  self_paced:
    alpha_performance:
      episode: abs
      rm: clip
    alpha_discount: false
    alpha_max: 100000.0
    alpha_offset: at_k_alpha
    trust_region_kl: old_new
    warmup_episodes: keep
  goal_gan:
    pretrain_uniform_share: 1.0
seed: 3
torch_threads: 1
