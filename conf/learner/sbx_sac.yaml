# SAC from sbx-rl (JAX; `make install EXTRAS=dev,sbx`) with the case's settings, as in sac.yaml;
# rmsprl/sbx_sac.py says what it changes. Everything else is sbx's defaults, which follow SB3's
# (tau, target entropy, two critics, Adam, log-std clipping) but for flax's initialisation.
_target_: rmsprl.sbx_sac.SAC
_partial_: true
_convert_: all
policy: MlpPolicy
gamma: ${case.gamma}
learning_rate: ${case.sac.learning_rate}
buffer_size: ${case.sac.buffer_size}
batch_size: ${case.sac.batch_size}
learning_starts: ${case.sac.learning_starts}
train_freq: ${case.sac.train_freq}  # one gradient step per train_freq env steps, as SB3's SAC
# Gradient steps per jitted call: trains every updates_per_call * train_freq env steps, that
# many steps at once, so the update-to-data ratio is SB3's. Larger is faster; the policy that
# acts is then up to updates_per_call * train_freq steps behind the data.
updates_per_call: 8
ent_coef: auto  # SB3's default: tuned, starting at 1.0
policy_kwargs:
  net_arch: ${case.sac.net_arch}
  activation_fn:  # the flax function for the case's torch class (torch.nn.Tanh -> flax.linen.tanh)
    _target_: rmsprl.sbx_sac.flax_activation
    name: ${case.sac.activation_fn}
device: cpu
verbose: 0
