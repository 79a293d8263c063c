# @package _global_
# What every grid search shares: where its runs go, and the seeds.
hydra:
  sweep:
    # multirun/<sweep>/<budget>/<the job's overrides>: deterministic, so running the same sweep
    # again resumes each unfinished run and skips the finished ones.
    dir: multirun/${hydra.job.config_name}/${hydra:runtime.choices.budget}
    subdir: ${hydra.job.override_dirname}
  job:
    config:
      override_dirname:
        # The budget is in the sweep's directory already; the progress bar changes no result;
        # a larger runner.iterations continues a run in its directory; tracking is not part
        # of a run (docs/tracking.md).
        exclude_keys: [budget, runner.progress_bar, runner.iterations, tracking,
          tracking.tracking_uri, tracking.experiment, tracking.artifacts, tracking.project,
          tracking.entity, tracking.mode]
  sweeper:
    params:
      seed: range(1,4)  # 3 seeds; `seed=range(1,11)` (or make … SEEDS=10) for 10
runner:
  progress_bar: false  # many runs log to one terminal
