# rmsprl — one curriculum run. `python -m rmsprl case=two_door teacher=spdl budget=paper seed=3`
defaults:
  - case: two_door
  - env: ${case}
  - teacher: rm_sprl
  - schema/runner/curriculum@runner  # before the learner: learner=batched_sac sets its runner
  - learner: sac
  - mapping: expert  # F for RM-guided SPRL: expert (case.mapping or the env's) or derived
  - schema/evaluation/target_contexts@evaluation
  # published (the code behind the paper's figures) or paper (the supplement's text); the
  # second file holds what the protocol sets for this case, where it sets anything.
  - protocol: published
  - optional protocol_case: ${protocol}_${case}
  - _self_
  - budget: quick
  # none, mlflow or wandb: where each run's config, metrics and final files are also sent
  # (docs/tracking.md); not part of the run: it changes neither its directory nor its config.
  - tracking: none
  # Hydra's logging without its log file: the app opens rmsprl.log once a start is accepted.
  - override hydra/job_logging: console
  - override hydra/help: rmsprl  # --help: the groups, their options and the stable overrides

seed: 1
torch_threads: 1  # two threads stall badly on small shared machines

# runner (n_step, iterations, eval_every: the budget's) and evaluation: their keys and
# defaults are rmsprl/schema.py's RunnerConfig and EvaluationConfig.
evaluation:
  episodes: ${case.eval_episodes}
  seed: 0

hydra:
  # Hydra's per-run metadata (.hydra/) is written by the app once a start is accepted
  # (rmsprl/rundir/hydra_run.py), so that a refused start leaves an existing run directory as it was.
  output_subdir: null
  callbacks:
    output_directory_check:
      _target_: rmsprl.app.hydra_callbacks.OutputDirectoryCheck
  run:
    # One directory per (case, teacher, budget, seed, other overrides): running the same
    # command again resumes the run there, or finds it finished.
    # <case>/<teacher>/<budget>/seed<seed>[/<other overrides>] (rmsprl/rundir/layout.py, run_path);
    # runner.iterations is not in it: a larger value continues the run there where it ended.
    dir: outputs/${rmsprl_run_path:${hydra:runtime.choices.case},${hydra:runtime.choices.teacher},${hydra:runtime.choices.budget},${seed},${hydra.job.override_dirname}}
  sweep:
    # A multirun's jobs go where the same single runs go, so figures and comparisons reuse
    # finished runs and resume unfinished ones (the grid searches of sweeps/ have their own).
    dir: outputs
    subdir: ${rmsprl_run_path:${hydra:runtime.choices.case},${hydra:runtime.choices.teacher},${hydra:runtime.choices.budget},${seed},${hydra.job.override_dirname}}
  job:
    name: rmsprl  # the run's log file is rmsprl.log
    chdir: false
    config:
      override_dirname:
        exclude_keys: [case, teacher, budget, seed, runner.progress_bar, runner.iterations,
          tracking, tracking.tracking_uri, tracking.experiment, tracking.artifacts,
          tracking.project, tracking.entity, tracking.mode]
