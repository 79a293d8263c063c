# The two-door grid (SPEC §3); the keys: rmsprl/schema.py, TwoDoorEnvConfig. The action map and
# the box are the supplement's here; protocol=published (the default) sets the published env's
# (conf/protocol_case/).
defaults:
  - /schema/env/two_door@_here_
  - _self_

id: rmsprl/TwoDoor-v0
action_map: equal_bins
# The box's cells, both ends inclusive: 5 × 5 with top-left corner (15, 20).
box:
  x: [15, 19]
  y: [20, 24]
