# @package _global_
# A demo of a few minutes (budgets.quick in the case file): the plumbing, not the paper's results.
# Fewer, shorter iterations, with K_OFFSET and K_α scaled down so the curriculum starts moving within it, and the episode cap
# and SAC's initial entropy coefficient and warm-up the case gives for it.
runner:
  n_step: ${case.budgets.quick.n_step}
  iterations: ${case.budgets.quick.iterations}
  eval_every: ${case.budgets.quick.eval_every}
case:
  self_paced:
    k_offset: ${case.budgets.quick.k_offset}
    k_alpha: ${case.budgets.quick.k_alpha}
env:
  max_episode_steps: ${case.budgets.quick.max_episode_steps}
learner:
  ent_coef: ${case.budgets.quick.ent_coef}
  learning_starts: ${case.budgets.quick.learning_starts}
