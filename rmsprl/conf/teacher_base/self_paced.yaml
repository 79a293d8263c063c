# What SPDL, Intermediate SPRL and RM-guided SPRL share; each method's file adds its estimator,
# its ζ, how its α reads the return, and its MDP. The numbers are the case's (supplement
# Table 1); the protocol's (conf/protocol/) are the ones where the published code and the
# supplement's text differ.
# Each key's type and meaning: rmsprl/schema.py, SelfPacedTeacherConfig.
defaults:
  - /schema/teacher/self_paced@_here_
  - _self_

initial: ${case.initial}
target: ${case.target}
epsilon: ${case.self_paced.epsilon}
k_offset: ${case.self_paced.k_offset}
k_alpha: ${case.self_paced.k_alpha}
sigma_lb: ${case.self_paced.sigma_lb}
kl_lb: ${case.self_paced.kl_lb}
gamma: ${case.gamma}
alpha_discount: ${protocol.self_paced.alpha_discount}  # α's numerator γ · mean R (true) or mean R
alpha_max: ${protocol.self_paced.alpha_max}  # an upper bound on α, or null
alpha_offset: ${protocol.self_paced.alpha_offset}  # after_k_alpha or at_k_alpha: the first α > 0
trust_region_kl: ${protocol.self_paced.trust_region_kl}  # new_old: KL(ρ_new ‖ ρ_old) <= ε; old_new
warmup_episodes: ${protocol.self_paced.warmup_episodes}  # drop or keep the episodes before K_OFFSET
# truncated: the importance weights' densities are the Gaussian's truncated to the context bounds,
# as contexts are drawn; gaussian: the untruncated ones (the published code)
importance_weights: truncated
optimizer:
  method: trust-constr
  options: {gtol: 1.0e-4, xtol: 1.0e-6, maxiter: 300}
