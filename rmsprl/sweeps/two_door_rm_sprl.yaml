# Grid search of supplement B.1 (SPEC §4): RM-guided SPRL, Case 1, the two-door grid.
# 3 x 2 x 2 x 2 x 2 x 4 = 192 settings, each for every seed (3 by default).
#   python -m rmsprl -m -cd sweeps -cn two_door_rm_sprl budget=paper
#   make sweep-two_door_rm_sprl BUDGET=paper LAUNCHER=joblib SEEDS=3
defaults:
  - config
  - common/sweep
  - common/self_paced
  - override case: two_door
  - override teacher: rm_sprl
  - _self_

hydra:
  sweeper:
    params:
      teacher.k_offset: 60,70   # K_OFFSET
      teacher.zeta: 0.96,0.98,1.0,1.2   # ζ
