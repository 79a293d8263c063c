# Each run (each seed) as a Weights & Biases run, offline unless configured, grouped by
# setting (docs/tracking.md).
# mode null: WANDB_MODE, else offline, its files under the run root (<root>/wandb; upload
# with `wandb sync`); a resumed run continues its W&B run. Needs the tracking extra
# (pip install 'rmsprl[tracking]').
defaults:
  - /schema/tracking/wandb@_here_
  - _self_

project: rmsprl
entity: null
mode: null
