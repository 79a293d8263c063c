# @package _global_
# GoalGAN (Florensa et al. 2018): a goal GAN proposing contexts of intermediate difficulty, on
# the plain MDP. No target distribution: it aims at the whole context space (supplement B.1).
defaults:
  - /schema/teacher/goal_gan@teacher
  - _self_

env:
  product: false
teacher:
  initial: ${case.initial}
  # The case's numbers (supplement Table 3).
  noise: ${case.goal_gan.noise}            # δ_NOISE: noise std as a share of each bound's range
  n_rollout: ${case.goal_gan.n_rollout}    # n_ROLLOUT: training episodes between GAN refits
  p_success: ${case.goal_gan.p_success}    # p_SUCCESS: share of contexts replayed from mastered goals
  # The method's own settings: the published experiments' code (deep_sprl's GoalGAN, which
  # the supplement's runs used, after Florensa et al.'s rllab-curriculum), unless noted.
  goal_rollouts: 2                # rollouts per proposed goal to estimate its success rate
  intermediate_band: [0.25, 0.75] # success rates labelled "intermediate" (SPEC §2)
  generator_layers: [256, 256]    # ReLU hidden layers, tanh output
  discriminator_layers: [128, 128]  # LeakyReLU(0.1) hidden layers, linear output
  latent_size: null               # null: the context dimension, as published
  learning_rate: 1.0e-3           # RMSprop, both networks
  batch_size: 64
  pretrain_samples: 1000
  # The share of the pretraining goals drawn uniformly over the context space, the rest from the
  # case's initial distribution: 1.0 in the published runs (protocol=published), 0.1 ours for
  # protocol=paper (the supplement is silent).
  pretrain_uniform_share: ${protocol.goal_gan.pretrain_uniform_share}
  pretrain_iterations: 500        # GAN iterations of the pretraining
  train_iterations: 250           # GAN iterations of each refit
  # c of the least-squares GAN: 0 in Florensa et al. (a = -1, b = 1, c = 0, after Mao et al.);
  # the published torch port used 1.
  generator_target: 0.0
  # A mastered goal joins the replay buffer only if farther than this share of the diagonal
  # of the context space from every goal already there.
  buffer_min_distance: 0.01
