"""rmsprl's Hydra plugin, the ``tpe`` sweeper: an Optuna study with pruning over a grid's values."""
