# Optuna's grid sampler (hydra-optuna-sweeper) over the same grid as Hydra's basic sweeper:
# `hydra/sweeper=optuna_grid` with the sweep files of sweeps/. Every grid point is run once;
# the ranking is the sweep report's (rmsprl.analysis.sweep_report), not Optuna's.
defaults:
  - optuna
  - override sampler: grid
  - _self_

# Each job returns its final evaluation return (the mean discounted return on the target
# contexts); Optuna records it as the trial's value.
direction: maximize
# A new study per invocation, in one SQLite file in the sweep directory: rerunning an
# interrupted sweep asks for the whole grid again, and the job directories (one per grid
# point) resume their runs or find them finished.
study_name: ${hydra.job.config_name}-${now:%Y-%m-%d_%H-%M-%S}
storage: sqlite:///${hydra.sweep.dir}/optuna.db
n_trials: 1000000  # capped at the grid's size by the grid sampler
n_jobs: 64         # trials handed to the launcher at once (a parallel launcher runs them together)
max_failure_rate: 1.0  # a failed job never stops the sweep (the report lists it as failed)
