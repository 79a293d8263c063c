# What learner=sac and learner=sbx_sac share: the case's settings (supplement B.1); the keys and
# SB3's defaults for the others: rmsprl/schema.py, SACConfig.
gamma: ${case.gamma}
learning_rate: ${case.sac.learning_rate}
buffer_size: ${case.sac.buffer_size}
batch_size: ${case.sac.batch_size}
learning_starts: ${case.sac.learning_starts}
train_freq: ${case.sac.train_freq}  # one gradient step per train_freq env steps
policy_kwargs:
  net_arch: ${case.sac.net_arch}
