# stable-baselines3 SAC with the case's settings (conf/learner_base/sac.yaml); everything else
# SB3's defaults.
defaults:
  - /schema/learner/sac@_here_
  - /learner_base/sac@_here_
  - _self_

policy_kwargs:
  activation_fn:
    _target_: hydra.utils.get_class
    path: ${case.sac.activation_fn}
