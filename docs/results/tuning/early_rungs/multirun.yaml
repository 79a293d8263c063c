hydra:
  run:
    dir: outputs/${rmsprl_run_path:${hydra:runtime.choices.case},${hydra:runtime.choices.teacher},${hydra:runtime.choices.budget},${seed},${hydra.job.override_dirname}}
  sweep:
    dir: /work/scratch/tune_tpe
    subdir: ${hydra.job.override_dirname}
  launcher:
    _target_: hydra_plugins.rmsprl_seed_groups.seed_groups_launcher.SeedGroupsLauncher
    n_jobs: 2
    max_seeds: 10
  sweeper:
    _target_: hydra_plugins.rmsprl_tuner.tpe_sweeper.TPESweeper
    params:
      seed: range(1,4)
      teacher.k_alpha: 0,5,10
      runner.n_step: 8192,16384
      teacher.kl_lb: 8000,10000
      teacher.epsilon: 0.05,0.1
      teacher.k_offset: 60,70
      teacher.zeta: 0.96,0.98,1.0,1.2
    study_name: ${hydra.job.config_name}
    storage: sqlite:///${hydra.sweep.dir}/tuning.db
    n_trials: 40
    max_env_steps: 2000000
    n_jobs: 2
    rungs:
    - 0.25
    - 0.5
    metric: eval_return
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 0
      n_startup_trials: 5
    pruner:
      _target_: optuna.pruners.MedianPruner
      n_startup_trials: 3
      n_warmup_steps: 0
  help:
    app_name: rmsprl
    header: "rmsprl: reward-machine-guided, self-paced reinforcement learning (Koprulu\
      \ & Topcu, UAI 2023).\n\nOne curriculum run:   rmsprl case=two_door teacher=rm_sprl\
      \ budget=quick seed=1\nSeveral (multirun):   rmsprl -m teacher=rm_sprl,spdl\
      \ 'seed=range(1,6)' budget=quick\nA grid search:        rmsprl -m -cn two_door_rm_sprl\
      \ budget=quick\nIts run directory:    outputs/<case>/<teacher>/<budget>/seed<seed>[/<other\
      \ overrides>];\n                      running the same command again resumes\
      \ it, or finds it finished."
    footer: 'The composed config: rmsprl <overrides> --cfg job.  Hydra''s own flags:
      rmsprl --hydra-help.

      Watch a trained policy: rmsprl-play <run dir>.  The README says more.'
    template: '${hydra.help.header}


      ${rmsprl_help:}


      ${hydra.help.footer}'
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks:
    output_directory_check:
      _target_: rmsprl.hydra_callbacks.OutputDirectoryCheck
  output_subdir: null
  overrides:
    hydra:
    - hydra/sweeper=tpe
    - hydra/launcher=seed_groups
    - hydra.launcher.n_jobs=2
    - hydra.sweep.dir=/work/scratch/tune_tpe
    - hydra.sweeper.n_jobs=2
    - hydra.sweeper.n_trials=40
    - hydra.sweeper.max_env_steps=2000000
    - hydra.mode=MULTIRUN
    task:
    - budget=quick
    - runner.iterations=40
    - learner=batched_sac
    - teacher.k_offset=5,10
    - teacher.k_alpha=0,3,6
    - runner.n_step=choice(2048)
    - teacher.kl_lb=choice(8000)
  job:
    name: rmsprl
    chdir: false
    override_dirname: learner=batched_sac,runner.n_step=choice(2048),teacher.k_alpha=0,3,6,teacher.k_offset=5,10,teacher.kl_lb=choice(8000)
    id: ???
    num: ???
    config_name: two_door_rm_sprl
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys:
        - budget
        - runner.progress_bar
        - runner.iterations
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/scratch
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/rmsprl/conf
      schema: file
      provider: main
    - path: rmsprl.sweeps
      schema: pkg
      provider: rmsprl-sweeps
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      budget: quick
      protocol: published
      mapping: expert
      learner: batched_sac
      teacher: rm_sprl
      case: two_door
      protocol_case: published_two_door
      env: two_door
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: console
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: rmsprl
      hydra/sweeper: tpe
      hydra/sweeper/pruner: median
      hydra/launcher: seed_groups
      hydra/output: default
  verbose: false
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
    k_offset: ${case.budgets.quick.k_offset}
    k_alpha: ${case.budgets.quick.k_alpha}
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
  max_episode_steps: ${case.budgets.quick.max_episode_steps}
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
  estimator: rm
  epsilon: ${case.self_paced.epsilon}
  zeta: ${case.self_paced.zeta.rm_sprl}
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
  alpha_performance: ${protocol.self_paced.alpha_performance.rm}
  alpha_discount: ${protocol.self_paced.alpha_discount}
  alpha_max: ${protocol.self_paced.alpha_max}
  alpha_offset: ${protocol.self_paced.alpha_offset}
  trust_region_kl: ${protocol.self_paced.trust_region_kl}
  warmup_episodes: ${protocol.self_paced.warmup_episodes}
  importance_weights: truncated
runner:
  _target_: rmsprl.seed_group.SeedGroupRunner
  _partial_: true
  n_step: ${case.budgets.quick.n_step}
  iterations: 40
  eval_every: ${case.budgets.quick.eval_every}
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
  learning_starts: ${case.budgets.quick.learning_starts}
  train_freq: ${case.sac.train_freq}
  ent_coef: ${case.budgets.quick.ent_coef}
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
