# Grid search of supplement B.1 (SPEC §4): GoalGAN, Case 1, the two-door grid.
# 2 x 2 x 2 = 8 settings, each for every seed (3 by default).
#   python -m rmsprl -m -cd sweeps -cn two_door_goal_gan budget=paper
#   make sweep-two_door_goal_gan BUDGET=paper LAUNCHER=joblib SEEDS=3
defaults:
  - config
  - common/sweep
  - common/goal_gan
  - override case: two_door
  - override teacher: goal_gan
  - _self_
