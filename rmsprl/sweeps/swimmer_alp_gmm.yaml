# Grid search of supplement B.1 (SPEC §4): ALP-GMM, Case 2, the customised Swimmer.
# 2 x 2 x 2 = 8 settings, each for every seed (3 by default).
#   python -m rmsprl -m -cd sweeps -cn swimmer_alp_gmm budget=paper
#   make sweep-swimmer_alp_gmm BUDGET=paper LAUNCHER=joblib SEEDS=3
defaults:
  - config
  - common/sweep
  - common/alp_gmm
  - override case: swimmer
  - override teacher: alp_gmm
  - _self_
