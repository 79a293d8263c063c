# stable-baselines3's SAC with the case's settings; everything else SB3's defaults. The
# settings every SAC learner shares are conf/learner_base/sac.yaml's.
defaults:
  - /schema/learner/sac@_here_
  - /learner_base/sac@_here_
  - _self_

policy_kwargs:
  activation_fn:
    _target_: hydra.utils.get_class
    path: ${case.sac.activation_fn}
