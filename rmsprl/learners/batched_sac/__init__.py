"""SAC for the seeds of one setting in lockstep: one learner, ``n_seeds`` independent SACs.

Every seed of a setting takes the same number of env steps per iteration, so the seeds can
share each call: one jitted action call for all seeds' observations (which also writes the
step stored before it), one jitted training call for all seeds' networks (which draws and
gathers their minibatches itself). Nothing of the algorithm changes: each seed is one SAC on
one env, with its own replay buffer, its own random stream and SB3's update-to-data ratio.
Parameters, optimiser states, entropy coefficients and replay buffers are stacked over a
leading seed axis; with ``seed_axis="map"`` each network and each Adam moment is one flat
vector (:class:`_Flat`).

What follows SB3's SAC (``stable_baselines3/sac/sac.py``, ``sac/policies.py``,
``common/buffers.py``), piece by piece:

- **Networks** (``SACPolicy``): an actor MLP (``net_arch``, ``activation_fn`` after every
  hidden layer) with linear mean and log-std heads, the log-std clipped to [-20, 2]
  (``LOG_STD_MIN``/``LOG_STD_MAX``, as sbx clips it too); two critic MLPs on (obs, action)
  (``n_critics=2``) and their target copies. Layers are initialised as torch's ``nn.Linear``
  (uniform in ±1/sqrt(fan_in), weights and biases), SB3's SAC initialisation.
- **Squashed Gaussian** (``SquashedDiagGaussianDistribution``): actions tanh(mean + std·ε),
  log-probability the Gaussian's minus sum log(1 - tanh² + 1e-6); deterministic actions
  tanh(mean). Actions live in [-1, 1] in the buffer and are rescaled to the env's bounds
  (``scale_action``/``unscale_action``).
- **Warm-up** (``OffPolicyAlgorithm._sample_action``): while a seed's step count is below
  ``learning_starts`` its actions are uniform over the action space.
- **Replay buffer** (``ReplayBuffer``): a ring of ``buffer_size`` transitions, minibatches drawn
  uniformly with replacement from the filled part; a truncated step stores the final
  observation as its next observation and ``done = terminated`` (``handle_timeout_termination``).
  It is one JAX array of rows, written in place by the jitted calls (donated).
- **Update** (``SAC.train``), per gradient step: the entropy-coefficient loss
  -(log α · (log π + target_entropy)).mean() with α taken before its own step; the critic
  target r + (1 - done) γ (min target-Q(s', a') - α log π(a'|s')); the critic loss
  0.5 Σ_critics MSE; the actor loss (α log π - min Q(s, ã)).mean() with the updated critics;
  then Polyak averaging of the targets with ``tau`` (0.005). Adam for all three, one learning
  rate. ``ent_coef='auto'`` learns α from log α = log(1.0) (``'auto_0.1'`` from 0.1),
  ``target_entropy='auto'`` is -dim(A); a float keeps α constant.
- **Schedule** (``collect_rollouts``/``train_freq``): one gradient step per ``train_freq`` env
  steps once past ``learning_starts`` (:meth:`SeedBatchedSAC.train_due`); :meth:`train` takes
  ``gradient_steps`` (or any ``k``) steps in one call, a ``lax.fori_loop``.

Each seed's random stream comes from its own seed alone (``PRNGKey(seed)``, split into an
initialisation key and the action, training and evaluation keys), so seed 3 draws the same
random numbers in a group of 10 as in a group of 5 or alone, and learns bit-identically in
any group: with ``seed_axis="map"`` every seed runs one compiled per-seed body, with
``seed_axis="vmap"`` (faster where the networks are small) every group is padded to a
multiple of ``lanes`` and runs one compiled program of that width (``_over_seeds``).

:meth:`state_dict` holds everything that changes (parameters, targets, optimiser states, α,
buffers, positions, keys, step counters); a learner restored with :meth:`load_state_dict`
continues bit-identically.

The pieces: :mod:`~rmsprl.learners.batched_sac.networks` (the networks, the squashed Gaussian, the
activations and torch's initialisation), :mod:`.update` (the jitted action
and training calls: the update, the warm-up, the replay buffer's writes and draws, and the flat
layout of the parameters), :mod:`~rmsprl.learners.batched_sac.learner` (:class:`SeedBatchedSAC`, the
façade: settings, the buffer's host side, the schedule, state and checkpoints; one seed's
:class:`SeedView`; :func:`from_policy_kwargs`, the config's constructor) and
:mod:`.export` (one seed as SB3's ``SAC.save`` writes it). The flax modules
keep their names (``_Linear``, ``_Actor``, ``_Critics``): a checkpoint's parameter trees carry
them.

XLA runs on one thread (as in :mod:`rmsprl.learners.sbx_sac`): the flag is set here, before JAX is
first imported, without importing sbx; the random draws are lowered unrolled
(:func:`rmsprl.learners.xla.unrolled_threefry`: the same numbers, fewer kernels).
"""

from __future__ import annotations

from rmsprl.learners import xla

xla.one_thread(__name__)  # before JAX is imported

from rmsprl.errors import ConfigError  # noqa: E402
from rmsprl.extras import install_hint  # noqa: E402

try:
    import flax.linen  # noqa: F401
    import jax  # noqa: F401
    import optax  # noqa: F401
except ImportError as err:
    raise ConfigError(
        "_target_",
        f"rmsprl.learners.batched_sac needs the sbx extra ({err}); {install_hint('sbx')}",
    ) from None

xla.unrolled_threefry()

from rmsprl.learners.batched_sac.learner import SeedBatchedSAC, SeedView, from_policy_kwargs  # noqa: E402
from rmsprl.learners.batched_sac.networks import activation  # noqa: E402

__all__ = ["SeedBatchedSAC", "SeedView", "activation", "from_policy_kwargs"]
