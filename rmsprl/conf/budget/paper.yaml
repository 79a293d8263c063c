# @package _global_
# The published budget (budgets.paper in the case file), with the supplement's K_OFFSET and K_α.
# The budget at which the paper's results can show: hours to days a run (README, "Budgets").
runner:
  n_step: ${case.budgets.paper.n_step}
  iterations: ${case.budgets.paper.iterations}
  eval_every: ${case.budgets.paper.eval_every}
