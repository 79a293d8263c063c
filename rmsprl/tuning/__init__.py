"""Tuning cheaper than the grid (``hydra/sweeper=tpe``): the study's loop (``tuner``)."""
