study: pendulum
settings:
  env_id: Pendulum-v1
  steps: 12000
  eval_every: 1000
  eval_episodes: 5
  eval_seed: 10000
  sac:
    gamma: 0.99
    learning_rate: 0.001
    buffer_size: 100000
    batch_size: 128
    learning_starts: 1000
    train_freq: 1
    ent_coef: auto
    net_arch:
    - 256
    - 256
    activation_fn: torch.nn.ReLU
wall_s:
  batched_sac: 836.4579655689995
  sb3_sac: 1915.6348854000025
