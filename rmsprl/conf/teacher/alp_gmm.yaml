# @package _global_
# ALP-GMM (Portelas et al. 2019): a Gaussian mixture over (context, absolute learning progress)
# and a bandit over its Gaussians, on the plain MDP. No target distribution.
defaults:
  - /schema/teacher/alp_gmm@teacher
  - _self_

env:
  product: false
teacher:
  # The case's numbers (supplement Table 3).
  p_rand: ${case.alp_gmm.p_rand}            # p_RAND: share of contexts drawn uniformly
  n_rollout: ${case.alp_gmm.n_rollout}      # n_ROLLOUT: episodes between GMM fits
  buffer_size: ${case.alp_gmm.buffer_size}  # s_BUFFER: episodes kept for the nearest-neighbour ALP
  # The method's own settings, teachDeepRL's defaults (Portelas et al.), which the published
  # experiments' code kept: 2 to 10 components, chosen by AIC, one EM initialisation each.
  components_min: 2
  components_max: 10
  criterion: aic                  # aic or bic
  em_inits: 1
