# Asynchronous successive halving: at each rung keep the best 1/reduction_factor of the trials
# that reached it. Its steps are iterations: min_resource is the first rung's iteration or less.
_target_: optuna.pruners.SuccessiveHalvingPruner
min_resource: 1
reduction_factor: 2
min_early_stopping_rate: 0
