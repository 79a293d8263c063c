# Grid search of supplement B.1 (SPEC §4): RM-guided SPRL, Case 2, the customised Swimmer.
# 3 x 2 x 2 x 2 x 2 x 4 = 192 settings, each for every seed (3 by default).
#   python -m rmsprl -m -cd sweeps -cn swimmer_rm_sprl budget=paper
#   make sweep-swimmer_rm_sprl BUDGET=paper LAUNCHER=joblib SEEDS=3
defaults:
  - config
  - common/sweep
  - common/self_paced
  - override case: swimmer
  - override teacher: rm_sprl
  - _self_

hydra:
  sweeper:
    params:
      teacher.k_offset: 5,10   # K_OFFSET
      teacher.zeta: 1,2,3,4   # ζ
