# No experiment tracking: the run directory holds everything (the default).
defaults:
  - /schema/tracking/none@_here_
  - _self_
