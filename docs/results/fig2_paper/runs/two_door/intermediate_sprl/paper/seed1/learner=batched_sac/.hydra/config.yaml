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
  initial: ${case.initial}
  target: ${case.target}
  estimator: episode
  epsilon: ${case.self_paced.epsilon}
  zeta: ${case.self_paced.zeta.intermediate_sprl}
  k_alpha: ${case.self_paced.k_alpha}
  k_offset: ${case.self_paced.k_offset}
  sigma_lb: ${case.self_paced.sigma_lb}
  kl_lb: ${case.self_paced.kl_lb}
  gamma: ${case.gamma}
  optimizer:
    method: trust-constr
    options:
      gtol: 0.0001
      xtol: 1.0e-06
      maxiter: 300
  alpha_performance: ${protocol.self_paced.alpha_performance.episode}
  alpha_discount: ${protocol.self_paced.alpha_discount}
  alpha_max: ${protocol.self_paced.alpha_max}
  alpha_offset: ${protocol.self_paced.alpha_offset}
  trust_region_kl: ${protocol.self_paced.trust_region_kl}
  warmup_episodes: ${protocol.self_paced.warmup_episodes}
  importance_weights: truncated
runner:
  _target_: rmsprl.seed_group.SeedGroupRunner
  _partial_: true
  n_step: ${case.budgets.paper.n_step}
  iterations: ${case.budgets.paper.iterations}
  eval_every: ${case.budgets.paper.eval_every}
  keep_checkpoints: 2
  progress_bar: false
learner:
  _target_: rmsprl.batched_sac.from_policy_kwargs
  _partial_: true
  _convert_: all
  gamma: ${case.gamma}
  learning_rate: ${case.sac.learning_rate}
  buffer_size: ${case.sac.buffer_size}
  batch_size: ${case.sac.batch_size}
  learning_starts: ${case.sac.learning_starts}
  train_freq: ${case.sac.train_freq}
  ent_coef: auto
  policy_kwargs:
    net_arch: ${case.sac.net_arch}
    activation_fn: ${case.sac.activation_fn}
  tau: 0.005
  gradient_steps: 1
  seed_axis: map
mapping:
  _target_: rmsprl.reward_machines.derive.expert_mapping
  _partial_: true
  _convert_: all
  entries: ${case.mapping}
evaluation:
  _target_: rmsprl.evaluation.Evaluator
  _partial_: true
  episodes: ${case.eval_episodes}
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
seed: 1
torch_threads: 1
