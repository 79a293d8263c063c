# SAC from sbx-rl, SB3's JAX port, with the case's settings (the sbx extra: pip install 'rmsprl[sbx]', or make install EXTRAS=dev,sbx in a checkout).
# As learner=sac (conf/learner_base/sac.yaml); rmsprl/learners/sbx_sac.py says what it changes. Everything else is
# sbx's defaults, which follow SB3's (tau, target entropy, two critics, Adam, log-std clipping)
# but for flax's initialisation.
defaults:
  - /schema/learner/sbx_sac@_here_
  - /learner_base/sac@_here_
  - _self_

# Larger is faster; the policy that acts is then up to updates_per_call * train_freq steps
# behind the data.
updates_per_call: 8
policy_kwargs:
  activation_fn:  # the flax function for the case's torch class (torch.nn.Tanh -> flax.linen.tanh)
    _target_: rmsprl.learners.sbx_sac.flax_activation
    name: ${case.sac.activation_fn}
