# No pruning: every trial runs in full (TPE alone).
_target_: optuna.pruners.NopPruner
