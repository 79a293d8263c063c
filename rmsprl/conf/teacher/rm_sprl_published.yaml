# @package _global_
# RM-guided SPRL as the published code ran it (its gradient cut), for comparison with rm_sprl.
# The RM-decomposed return term was held constant in the optimisation (its importance weights were NumPy constants), so the gradient
# comes only from −α·KL and the curriculum walks to the target as fast as the trust region
# allows, whatever the learner does. A reproduction of the published behaviour, for comparison
# with `rm_sprl`; not a method we recommend.
defaults:
  - /teacher_base/self_paced@teacher
  - _self_

env:
  product: true
teacher:
  estimator: rm_published
  zeta: ${case.self_paced.zeta.rm_sprl}
  alpha_performance: ${protocol.self_paced.alpha_performance.rm}  # clip: max(0, ·); abs: |·|
