# Stop a trial whose value at a rung is below the median of the other trials' at that rung.
_target_: optuna.pruners.MedianPruner
n_startup_trials: 3  # trials that are never pruned, so the median means something
n_warmup_steps: 0
