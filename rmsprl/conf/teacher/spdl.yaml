# @package _global_
# SPDL (Klink et al. 2020): the self-paced teacher with Ĵ, on the plain MDP.
defaults:
  - /teacher_base/self_paced@teacher
  - _self_

env:
  product: false
teacher:
  estimator: episode
  zeta: ${case.self_paced.zeta.spdl}
  alpha_performance: ${protocol.self_paced.alpha_performance.episode}  # clip: max(0, ·); abs: |·|
