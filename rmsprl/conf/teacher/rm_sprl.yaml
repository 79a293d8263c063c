# @package _global_
# RM-guided SPRL: the self-paced teacher with the RM-decomposed estimate Ĵ_RM, on the product MDP.
defaults:
  - /teacher_base/self_paced@teacher
  - _self_

env:
  product: true
teacher:
  estimator: rm
  zeta: ${case.self_paced.zeta.rm_sprl}
  alpha_performance: ${protocol.self_paced.alpha_performance.rm}  # clip: max(0, ·); abs: |·|
