# Each run (each seed) as an MLflow run: its config, metrics.csv's columns per iteration, its
# policy and teacher (docs/tracking.md).
# The store: tracking_uri, else MLFLOW_TRACKING_URI, else a file store under the run root
# (<root>/mlruns); a resumed run continues its MLflow run. Needs the tracking extra
# (pip install 'rmsprl[tracking]').
defaults:
  - /schema/tracking/mlflow@_here_
  - _self_

tracking_uri: null
experiment: rmsprl
artifacts: true
