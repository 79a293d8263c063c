# Grid search of supplement B.1 (SPEC §4): GoalGAN, Case 2, the customised Swimmer.
# 2 x 2 x 2 = 8 settings, each for every seed (3 by default).
#   python -m rmsprl -m -cd sweeps -cn swimmer_goal_gan budget=paper
#   make sweep-swimmer_goal_gan BUDGET=paper LAUNCHER=joblib SEEDS=3
defaults:
  - config
  - common/sweep
  - common/goal_gan
  - override case: swimmer
  - override teacher: goal_gan
  - _self_
