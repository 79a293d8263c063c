"""Upper bounds on config values that would otherwise exhaust memory, disk or time.

Every bound is far above what the supplement's budgets use (the largest, in brackets), so no
published setting comes near one; a value above a bound is refused before any work, in one line
(docs/configs.md, "Bad input"). These are properties of the software, not hyperparameters: a
study that needs more changes them here.
"""

from __future__ import annotations

# seed: SB3 seeds NumPy's legacy generator, which takes 0 .. 2**32 - 1.
MAX_SEED = 2**32 - 1
# torch_threads [1]
MAX_TORCH_THREADS = 256
# runner.n_step, env steps per iteration [16384]
MAX_N_STEP = 10_000_000
# runner.iterations [350]
MAX_ITERATIONS = 100_000
# runner.n_step x runner.iterations, env steps of the whole run [350 x 16384 = 5.7e6]: days of
# compute at the few thousand steps per second a CPU learner manages.
MAX_ENV_STEPS = 100_000_000
# runner.keep_checkpoints [2]: each checkpoint holds the replay buffer.
MAX_KEEP_CHECKPOINTS = 100
# evaluation.episodes [100]: one env is built per episode, and each evaluation runs them all.
MAX_EVAL_EPISODES = 10_000
# learner.buffer_size, transitions held in memory [500000]
MAX_BUFFER_SIZE = 10_000_000
# learner.batch_size [256]
MAX_BATCH_SIZE = 65_536
# learner.updates_per_call (learner=sbx_sac) [8]
MAX_UPDATES_PER_CALL = 4096
# env.max_episode_steps [10000, the registered Swimmer cap]: every evaluation runs each episode
# to its end.
MAX_EPISODE_STEPS = 1_000_000
# learner.lanes (learner=batched_sac, seed_axis=vmap) [10]: every group is padded to a multiple.
MAX_LANES = 1024
# Layer widths of a learner's networks (net_arch): a 65,536-wide 256-input layer is 64 MiB.
MAX_WIDTH = 65_536
