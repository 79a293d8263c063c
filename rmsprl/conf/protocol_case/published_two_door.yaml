# @package _global_
# protocol=published, Case 1 (conf/protocol/published.yaml says where the code is).
env:
  # environments/two_door/contextual_two_door_discrete.py: action space Box(0, 1),
  # act = round(action * 3): 0 y+1 (away from the doors), 1 x+1, 2 y-1 (toward them), 3 x-1
  action_map: rounded
  # contextual_two_door_discrete_2d.py: chest context -2 -> column round(2/8·40) = 10; the chest
  # spans [10, 15] x [15, 20], both ends inclusive (_chest_shape 5, compared with <=)
  box:
    x: [10, 15]
    y: [15, 20]
