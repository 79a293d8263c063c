# @package _global_
# Intermediate SPRL: the self-paced teacher with the episode estimate Ĵ, on the product MDP.
defaults:
  - /teacher_base/self_paced@teacher
  - _self_

env:
  product: true
teacher:
  estimator: episode
  zeta: ${case.self_paced.zeta.intermediate_sprl}
  alpha_performance: ${protocol.self_paced.alpha_performance.episode}  # clip: max(0, ·); abs: |·|
