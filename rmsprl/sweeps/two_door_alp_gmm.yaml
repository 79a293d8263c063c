# Grid search of supplement B.1 (SPEC §4): ALP-GMM, Case 1, the two-door grid.
# 2 x 2 x 2 = 8 settings, each for every seed (3 by default).
#   python -m rmsprl -m -cd sweeps -cn two_door_alp_gmm budget=paper
#   make sweep-two_door_alp_gmm BUDGET=paper LAUNCHER=joblib SEEDS=3
defaults:
  - config
  - common/sweep
  - common/alp_gmm
  - override case: two_door
  - override teacher: alp_gmm
  - _self_
