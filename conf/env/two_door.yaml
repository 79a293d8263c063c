# The two-door grid (SPEC §3). `product` appends the one-hot RM state to the observation;
# teachers that need the product MDP set it. The action map and the box are the supplement's
# here; protocol=published (the default) sets the published env's (conf/protocol_case/).
_target_: gymnasium.make
_partial_: true
id: rmsprl/TwoDoor-v0
product: false
max_episode_steps: null  # null: the registered cap, 4800 steps (SPEC §3)
# equal_bins: four equal bins of [-1, 1] for up (toward the doors), down, left, right;
# rounded: move = round-half-even(3 · (a + 1) / 2) for down, right, up, left (the published env)
action_map: equal_bins
# The box's cells, both ends inclusive: 5 × 5 with top-left corner (15, 20).
box:
  x: [15, 19]
  y: [20, 24]
