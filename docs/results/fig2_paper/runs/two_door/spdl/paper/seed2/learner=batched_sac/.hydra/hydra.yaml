hydra:
  run:
    dir: outputs/${rmsprl_run_path:${hydra:runtime.choices.case},${hydra:runtime.choices.teacher},${hydra:runtime.choices.budget},${seed},${hydra.job.override_dirname}}
  sweep:
    dir: outputs
    subdir: ${rmsprl_run_path:${hydra:runtime.choices.case},${hydra:runtime.choices.teacher},${hydra:runtime.choices.budget},${seed},${hydra.job.override_dirname}}
  launcher:
    _target_: hydra_plugins.rmsprl_seed_groups.seed_groups_launcher.SeedGroupsLauncher
    n_jobs: 2
    max_seeds: 10
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params: null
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
    - hydra.sweep.dir=outputs
    - hydra/launcher=seed_groups
    - hydra.launcher.n_jobs=2
    - hydra.mode=MULTIRUN
    task:
    - case=two_door
    - teacher=spdl
    - seed=2
    - budget=paper
    - runner.progress_bar=False
    - learner=batched_sac
  job:
    name: rmsprl
    chdir: false
    override_dirname: learner=batched_sac
    id: rmsprl_1
    num: 1
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys:
        - case
        - teacher
        - budget
        - seed
        - runner.progress_bar
        - runner.iterations
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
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
    output_dir: /work/main/outputs/two_door/spdl/paper/seed2/learner=batched_sac
    choices:
      budget: paper
      protocol: published
      mapping: expert
      learner: batched_sac
      teacher: spdl
      case: two_door
      protocol_case: published_two_door
      env: two_door
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: console
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: rmsprl
      hydra/sweeper: basic
      hydra/launcher: seed_groups
      hydra/output: default
  verbose: false
