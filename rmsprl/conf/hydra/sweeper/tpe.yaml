# An Optuna study over a sweep file's grid, with pruning (rmsprl.tuning.tuner, hydra_plugins/rmsprl_tuner):
# each trial is one setting drawn by TPE, run for every seed and measured in rungs where the
# pruner may stop it; the study is kept in SQLite and running the command again continues it.
#   python -m rmsprl -m -cn two_door_rm_sprl hydra/sweeper=tpe budget=paper
#   make sweep-two_door_rm_sprl SWEEPER=tpe TRIALS=40
defaults:
  - tpe_base
  - pruner: median
  - _self_

sampler:
  _target_: optuna.samplers.TPESampler
  seed: 0               # the study's draws (same seed and results: the same study)
  n_startup_trials: 5   # random settings before TPE models the results
  # Trials still running count as bad results, so that trials run together (n_jobs > 1)
  # draw different settings instead of the same one again.
  constant_liar: true
