# @package _global_
# Hours, not days: longer iterations than quick, and more (budgets.long in the case file).
# The quick budget's episode cap, initial entropy coefficient and warm-up, with K_OFFSET and K_α
# in between. Two-door: 120 x 4096 steps, about ten minutes a run on one core.
runner:
  n_step: ${case.budgets.long.n_step}
  iterations: ${case.budgets.long.iterations}
  eval_every: ${case.budgets.long.eval_every}
case:
  self_paced:
    k_offset: ${case.budgets.long.k_offset}
    k_alpha: ${case.budgets.long.k_alpha}
env:
  max_episode_steps: ${case.budgets.long.max_episode_steps}
learner:
  ent_coef: ${case.budgets.long.ent_coef}
  learning_starts: ${case.budgets.long.learning_starts}
