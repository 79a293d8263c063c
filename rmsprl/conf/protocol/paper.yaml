# The protocol as the supplement's text describes it (SPEC §2–§4). The values of the case and
# env files, and these for the teachers. The published code, which made the figures, differs
# (conf/protocol/published.yaml, the default).
name: paper
self_paced:
  alpha_performance:
    episode: clip  # α = ζ · max(0, γ · mean R) / KL (SPEC §2)
    rm: clip
  alpha_discount: true  # the supplement's numerator starts at γ^1: γ · mean R
  alpha_max: null
  alpha_offset: after_k_alpha  # α = 0 for the first K_α updates
  trust_region_kl: new_old  # KL(ρ(·|ν) ‖ ρ(·|ν_{k-1})) <= ε
  warmup_episodes: drop  # the first update, after K_OFFSET iterations, sees its own episodes
goal_gan:
  # Our choice (the supplement is silent): a share of the pretraining goals drawn uniformly over
  # the context space, the rest from the case's initial distribution.
  pretrain_uniform_share: 0.1
