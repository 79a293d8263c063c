# The learner-equivalence study on Pendulum-v1 (python bench/learner_equivalence.py):
# SB3's SAC and the seed-batched SAC (rmsprl/learners/batched_sac/) with the same settings, the
# MuJoCo cases' network shape (256 x 256 ReLU, supplement B.1), rl-baselines3-zoo's learning
# rate for Pendulum (1e-3) and a smaller minibatch than its 256, so that both learners' 5 seeds
# fit in about 20 CPU-minutes here. Not a group of the app's config.
env_id: Pendulum-v1
steps: 12000  # env steps per seed
eval_every: 1000  # env steps between evaluations
eval_episodes: 5  # deterministic episodes per evaluation, seeds eval_seed + k
eval_seed: 10000
sac:
  gamma: 0.99
  learning_rate: 1.0e-3
  buffer_size: 100000
  batch_size: 128
  learning_starts: 1000
  train_freq: 1
  ent_coef: auto
  net_arch: [256, 256]
  activation_fn: torch.nn.ReLU
