# Grid search of supplement B.1 (SPEC §4): ALP-GMM, Case 3, the customised HalfCheetah.
# 2 x 2 x 2 = 8 settings, each for every seed (3 by default).
#   python -m rmsprl -m -cd sweeps -cn halfcheetah_alp_gmm budget=paper
#   make sweep-halfcheetah_alp_gmm BUDGET=paper LAUNCHER=joblib SEEDS=3
defaults:
  - config
  - common/sweep
  - common/alp_gmm
  - override case: halfcheetah
  - override teacher: alp_gmm
  - _self_
