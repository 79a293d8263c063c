# @package _global_
# SB3's SAC for many seeds at once: a multirun's seeds trained in lockstep in one process (JAX).
# One process per group of seeds that differ only in `seed` (rmsprl/loop/seed_group.py; a single
# run is a group of one): each seed is SB3's SAC with the case's settings
# (conf/learner_base/sac.yaml), the learner rmsprl/learners/batched_sac/, JAX (the sbx extra).
# docs/batched_sac.md says what it changes and what it keeps. `runner._target_` is the one place
# that chooses the lockstep driver (rmsprl/loop/driver.py).
defaults:
  - /schema/learner/batched_sac@learner
  - /learner_base/sac@learner
  - _self_

runner:
  _target_: rmsprl.loop.seed_group.SeedGroupRunner
learner:
  policy_kwargs:
    activation_fn: ${case.sac.activation_fn}  # a torch class's name (torch.nn.Tanh)
  # How the seeds share each jitted call: the case's choice (vmap for small networks, where a
  # call's time is its operations' count; map for large ones, where it is their arithmetic).
  seed_axis: ${oc.select:case.sac.seed_axis,map}
