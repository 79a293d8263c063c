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

XLA runs on one thread (as in :mod:`rmsprl.sbx_sac`): the flag is set here, before JAX is first
imported, without importing sbx; the random draws are lowered unrolled
(:func:`rmsprl.xla.unrolled_threefry`: the same numbers, fewer kernels).
"""

from __future__ import annotations

import functools
import itertools
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from types import SimpleNamespace
from typing import Any

log = logging.getLogger(__name__)

from rmsprl import xla  # noqa: E402  (before JAX: XLA on one thread)

xla.one_thread(__name__)

import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402

from rmsprl.errors import ConfigError, require  # noqa: E402
from rmsprl.extras import install_hint  # noqa: E402

try:
    import flax.linen as nn
    import jax
    import jax.numpy as jnp
    import optax
except ImportError as err:
    raise ConfigError(
        "_target_", f"rmsprl.batched_sac needs the sbx extra ({err}); {install_hint('sbx')}"
    ) from None

xla.unrolled_threefry()

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SB3's sac/policies.py
SQUASH_EPS = 1e-6  # SB3's SquashedDiagGaussianDistribution epsilon
# The replay buffer's columns of one value, whose arrays SB3 keeps without a last axis.
_SCALAR_COLUMNS = frozenset({"rewards", "dones"})

_ACTIVATIONS: dict[str, Callable[[jax.Array], jax.Array]] = {
    "relu": nn.relu,
    "tanh": nn.tanh,
    "elu": nn.elu,
    "gelu": partial(nn.gelu, approximate=False),  # torch's GELU is the exact one
    "silu": nn.silu,
    "leakyrelu": nn.leaky_relu,  # both slope 0.01
    "leaky_relu": nn.leaky_relu,
    "sigmoid": nn.sigmoid,
    "softplus": nn.softplus,
}


def activation(value: Any) -> Callable[[jax.Array], jax.Array]:
    """The flax function for ``value``: a torch class (``torch.nn.Tanh``), its dotted name, a
    short name (``tanh``) or a JAX callable, taken as it is."""
    if isinstance(value, str):
        name = value.rsplit(".", 1)[-1].lower()
    elif isinstance(value, type):
        name = value.__name__.lower()
    elif callable(value):
        return value
    else:
        name = repr(value)
    if name not in _ACTIVATIONS:
        raise ConfigError(
            "activation_fn", f"no flax activation for {value!r}; known: {sorted(_ACTIVATIONS)}"
        )
    return _ACTIVATIONS[name]


def _torch_activation(value: Any) -> type:
    """The torch class for an activation given as a torch class or its dotted name."""
    import torch

    if isinstance(value, type) and issubclass(value, torch.nn.Module):
        return value
    name = str(value)
    found = getattr(torch.nn, name.rsplit(".", 1)[-1], None) if name.startswith("torch.") else None
    require(isinstance(found, type), "activation_fn", f"no torch class for {value!r}; pass one")
    return found


def _torch_uniform(fan_in: int) -> Callable[..., jax.Array]:
    """torch's ``nn.Linear`` initialisation: uniform in ±1/sqrt(fan_in)."""
    bound = 1.0 / math.sqrt(fan_in)

    def init(key: jax.Array, shape: Sequence[int], dtype: Any = jnp.float32) -> jax.Array:
        return jax.random.uniform(key, shape, dtype, -bound, bound)

    return init


class _Linear(nn.Module):
    features: int

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        init = _torch_uniform(x.shape[-1])
        return nn.Dense(self.features, kernel_init=init, bias_init=init)(x)


class _Actor(nn.Module):
    """SB3's SAC actor: the MLP, then the mean and the clipped log-std heads."""

    net_arch: tuple[int, ...]
    action_dim: int
    activation_fn: Callable[[jax.Array], jax.Array]

    @nn.compact
    def __call__(self, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        x = obs
        for width in self.net_arch:
            x = self.activation_fn(_Linear(width)(x))
        mean = _Linear(self.action_dim)(x)
        # ALGO LOGIC: log-std clipped as SB3 (clamp) and sbx (clip) do
        log_std = jnp.clip(_Linear(self.action_dim)(x), LOG_STD_MIN, LOG_STD_MAX)
        return mean, log_std


class _Critics(nn.Module):
    """SB3's ``ContinuousCritic`` with ``n_critics=2``: Q-values of shape [2, batch, 1]."""

    net_arch: tuple[int, ...]
    activation_fn: Callable[[jax.Array], jax.Array]

    @nn.compact
    def __call__(self, obs: jax.Array, actions: jax.Array) -> jax.Array:
        qs = []
        for _ in range(2):
            x = jnp.concatenate([obs, actions], axis=-1)
            for width in self.net_arch:
                x = self.activation_fn(_Linear(width)(x))
            qs.append(_Linear(1)(x))
        return jnp.stack(qs)


def _squashed_sample(
    mean: jax.Array, log_std: jax.Array, key: jax.Array
) -> tuple[jax.Array, jax.Array]:
    """An action in [-1, 1] and its log-probability (SB3's ``action_log_prob``)."""
    std = jnp.exp(log_std)
    # ALGO LOGIC: reparameterised Gaussian sample, squashed by tanh
    gaussian = mean + std * jax.random.normal(key, mean.shape, mean.dtype)
    action = jnp.tanh(gaussian)
    log_prob = -0.5 * ((gaussian - mean) / std) ** 2 - log_std - 0.5 * jnp.log(2 * jnp.pi)
    # ALGO LOGIC: tanh correction, SB3's epsilon
    log_prob = log_prob.sum(-1) - jnp.log(1 - action**2 + SQUASH_EPS).sum(-1)
    return action, log_prob


def _positive_int(value: Any, field: str, minimum: int = 1) -> int:
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= minimum
    require(ok, field, f"must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _net_arch(value: Any) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(actor, critic) layer widths from a list (both) or SB3's ``{"pi": ..., "qf": ...}``."""
    if isinstance(value, dict) or hasattr(value, "keys"):
        require(set(value.keys()) == {"pi", "qf"}, "net_arch", f"needs pi and qf, got {value!r}")
        pi, qf = value["pi"], value["qf"]
    else:
        pi = qf = value
    out = []
    for widths in (pi, qf):
        require(
            isinstance(widths, Sequence | np.ndarray) and not isinstance(widths, str),
            "net_arch",
            f"must be a list of layer widths, got {value!r}",
        )
        out.append(tuple(_positive_int(w, "net_arch") for w in widths))
    return out[0], out[1]


@dataclass(frozen=True)
class _Spec:
    """What the jitted functions depend on (hashable: their cache key)."""

    obs_dim: int
    act_dim: int
    pi_arch: tuple[int, ...]
    qf_arch: tuple[int, ...]
    activation_fn: Callable[[jax.Array], jax.Array]
    low: tuple[float, ...]
    high: tuple[float, ...]
    gamma: float
    tau: float
    target_entropy: float
    learn_alpha: bool
    log_alpha0: float
    learning_rate: float
    seed_axis: str
    lanes: int


def _over_seeds(f: Callable[..., Any], seed_axis: str, lanes: int) -> Callable[..., Any]:
    """``f`` applied to each seed's slice of its arguments (leading axis), in one XLA program.

    ``"map"``: ``jax.lax.map(f)``, one compiled body run seed after seed, the same whatever the
    group's width. ``"vmap"``: ``jax.vmap(f)`` over ``lanes`` seeds at a time, the seeds'
    operations batched (fewer, larger kernels: faster where the networks are small); the
    leading axis is a multiple of ``lanes`` (the learner pads its group), several chunks of
    ``lanes`` run one after another. Either way every seed runs the same compiled program
    whatever its group: XLA picks a batched kernel's algorithm by its shape, so a program of
    another width could round a seed's numbers differently, while the lanes of one program
    compute alike (``tests/test_batched_sac.py`` checks a seed alone, in groups of 5, 10 and
    15 and in every lane).
    """
    if seed_axis == "map":
        return lambda *args: jax.lax.map(lambda xs: f(*xs), args)
    batched = jax.vmap(f)

    def chunked(*args: Any) -> Any:
        width = jax.tree.leaves(args)[0].shape[0]
        split = jax.tree.map(lambda x: x.reshape(width // lanes, lanes, *x.shape[1:]), args)
        out = jax.lax.map(lambda xs: batched(*xs), split)
        return jax.tree.map(lambda x: x.reshape(width, *x.shape[2:]), out)

    return chunked


class _Flat:
    """A parameter tree held as one flat vector: its leaves in tree order, each raveled (the
    order of ``jax.flatten_util.ravel_pytree``).

    The learner keeps each network, and each of its Adam moments, as one such vector, so that
    a jitted call handles a dozen arrays instead of a hundred (every array costs the seed loop
    a slice and an update, and Adam a kernel); :meth:`tree` gives back flax's tree, what the
    networks apply and what checkpoints hold. Works on numpy and JAX arrays with any leading
    (seed) axes.
    """

    def __init__(self, tree: Any) -> None:
        leaves, self.treedef = jax.tree.flatten(tree)
        self.shapes = [tuple(leaf.shape) for leaf in leaves]
        sizes = [math.prod(shape) for shape in self.shapes]
        self.offsets = [0, *itertools.accumulate(sizes)]
        self.size = self.offsets[-1]

    def tree(self, flat: Any) -> Any:
        """The tree of ``flat`` (``[..., size]``), its leaves ``[..., *shape]``."""
        lead = flat.shape[:-1]
        spans = itertools.pairwise(self.offsets)
        leaves = [
            flat[..., a:b].reshape(*lead, *shape)
            for (a, b), shape in zip(spans, self.shapes, strict=True)
        ]
        return jax.tree.unflatten(self.treedef, leaves)

    def flat(self, tree: Any) -> Any:
        """Inverse of :meth:`tree`."""
        leaves = self.treedef.flatten_up_to(tree)
        lead = leaves[0].shape[: leaves[0].ndim - len(self.shapes[0])]
        xp = jnp if isinstance(leaves[0], jax.Array) else np
        return xp.concatenate([xp.reshape(leaf, (*lead, -1)) for leaf in leaves], axis=-1)


# The learner's state: which entries are a network's flat vector (and whose layout), and which
# an Adam state over one (its moments flat in that layout).
_NETWORKS = {"actor": "actor", "critic": "critic", "critic_target": "critic"}
_OPTIMISERS = {"actor_opt": "actor", "critic_opt": "critic"}


def _convert_state(state: dict[str, Any], layouts: dict[str, _Flat], to_tree: bool) -> dict:
    """The learner's state with its flat vectors as flax trees (``to_tree``) or back."""

    def convert(layout: _Flat, value: Any) -> Any:
        return layout.tree(value) if to_tree else layout.flat(value)

    out = dict(state)
    for name, network in _NETWORKS.items():
        out[name] = convert(layouts[network], state[name])
    for name, network in _OPTIMISERS.items():
        adam, *rest = state[name]
        layout = layouts[network]
        moments = {"mu": convert(layout, adam.mu), "nu": convert(layout, adam.nu)}
        out[name] = (adam._replace(**moments), *rest)
    return out


@functools.cache
def _functions(spec: _Spec) -> SimpleNamespace:
    """The jitted functions for one setting, shared by every learner with that setting (a
    second learner, a restored one, compiles nothing again)."""
    actor = _Actor(spec.pi_arch, spec.act_dim, spec.activation_fn)
    critic = _Critics(spec.qf_arch, spec.activation_fn)
    optimizer = optax.adam(spec.learning_rate)  # torch's Adam: eps 1e-8
    obs_dim, act_dim = spec.obs_dim, spec.act_dim
    low, high = jnp.asarray(spec.low), jnp.asarray(spec.high)
    log_alpha0 = spec.log_alpha0
    gamma, tau, target_entropy = spec.gamma, spec.tau, spec.target_entropy
    learn_alpha = spec.learn_alpha
    axis = (spec.seed_axis, spec.lanes)
    obs0, act0 = jnp.zeros((1, obs_dim)), jnp.zeros((1, act_dim))
    key0 = jax.random.PRNGKey(0)
    layouts = {
        "actor": _Flat(jax.eval_shape(actor.init, key0, obs0)),
        "critic": _Flat(jax.eval_shape(critic.init, key0, obs0, act0)),
    }
    actor_tree, critic_tree = layouts["actor"].tree, layouts["critic"].tree

    def unscale(a: jax.Array) -> jax.Array:  # SB3's unscale_action: [-1, 1] → [low, high]
        return low + 0.5 * (a + 1.0) * (high - low)

    def init_one(key: jax.Array) -> tuple[dict[str, Any], dict[str, jax.Array]]:
        actor_key, critic_key, act_key, train_key, eval_key = jax.random.split(key, 5)
        actor_params = layouts["actor"].flat(actor.init(actor_key, obs0))
        critic_params = layouts["critic"].flat(critic.init(critic_key, obs0, act0))
        log_alpha = jnp.asarray(log_alpha0, jnp.float32)
        state = {
            "actor": actor_params,
            "critic": critic_params,
            "critic_target": jnp.copy(critic_params),
            "log_ent_coef": log_alpha,
            "actor_opt": optimizer.init(actor_params),
            "critic_opt": optimizer.init(critic_params),
            "ent_coef_opt": optimizer.init(log_alpha),
        }
        return state, {"act": act_key, "train": train_key, "eval": eval_key}

    init = jax.jit(jax.vmap(init_one))

    # ------------------------------------------------------------------ the replay buffer
    # One row per transition, [obs, action in [-1, 1], reward, next obs, done], in one array
    # [n_seeds, buffer_size, width] that the jitted calls write (donated: in place) and read.
    widths = {"observations": obs_dim, "actions": act_dim, "rewards": 1}
    widths |= {"next_observations": obs_dim, "dones": 1}
    ends = list(itertools.accumulate(widths.values()))
    bounds = {name: (end - w, end) for (name, w), end in zip(widths.items(), ends, strict=True)}

    def put(buffer: jax.Array, pos: jax.Array, row: jax.Array) -> jax.Array:
        return jax.lax.dynamic_update_slice(buffer, row[:, None, :], (0, pos, 0))

    def unpack(rows: jax.Array) -> tuple[jax.Array, ...]:
        parts = tuple(rows[..., a:b] for a, b in bounds.values())
        obs, actions, rewards, next_obs, dones = parts
        return obs, actions, rewards[..., 0], next_obs, dones[..., 0]

    # ------------------------------------------------------------------ acting

    def act_one(params, key, obs, random, deterministic):
        key, noise_key, uniform_key = jax.random.split(key, 3)
        mean, log_std = actor.apply(actor_tree(params), obs[None])
        if deterministic:
            policy_action = jnp.tanh(mean)
        else:
            policy_action, _ = _squashed_sample(mean, log_std, noise_key)
        # ALGO LOGIC: uniform random actions before learning_starts (SB3's _sample_action)
        uniform = jax.random.uniform(uniform_key, (act_dim,), jnp.float32, -1.0, 1.0)
        action = jnp.where(random, uniform, policy_action[0])
        return unscale(action), key

    def act_all(actor_params, keys, obs, random, deterministic):
        return _over_seeds(partial(act_one, deterministic=deterministic), *axis)(
            actor_params, keys, obs, random
        )

    act = jax.jit(act_all, static_argnames="deterministic")

    @partial(jax.jit, static_argnames="deterministic", donate_argnames="buffer")
    def store_act(buffer, pos, row, actor_params, keys, obs, random, deterministic):
        return put(buffer, pos, row), *act_all(actor_params, keys, obs, random, deterministic)

    store = jax.jit(put, donate_argnames="buffer")

    def predict_one(params, key, obs, deterministic):
        mean, log_std = actor.apply(actor_tree(params), obs)
        if deterministic:
            return unscale(jnp.tanh(mean)), key
        key, noise_key = jax.random.split(key)
        action, _ = _squashed_sample(mean, log_std, noise_key)
        return unscale(action), key

    @partial(jax.jit, static_argnames="deterministic")
    def predict(actor_params, i, key, obs, deterministic):
        return predict_one(actor_params[i], key, obs, deterministic)

    @partial(jax.jit, static_argnames="deterministic")
    def predict_all(actor_params, keys, obs, advance, deterministic):
        actions, new_keys = _over_seeds(partial(predict_one, deterministic=deterministic), *axis)(
            actor_params, keys, obs
        )
        return actions, jnp.where(advance[:, None], new_keys, keys)

    # ------------------------------------------------------------------ training

    def gradient_step(state, key, batch):
        obs, actions, rewards, next_obs, dones = batch
        key, pi_key, next_key = jax.random.split(key, 3)
        alpha = jnp.exp(state["log_ent_coef"])  # α before its own update (SB3)

        # ALGO LOGIC: soft Bellman target from the target critics, min over the two
        next_mean, next_log_std = actor.apply(actor_tree(state["actor"]), next_obs)
        next_actions, next_log_prob = _squashed_sample(next_mean, next_log_std, next_key)
        target_critics = critic_tree(state["critic_target"])
        next_q = critic.apply(target_critics, next_obs, next_actions).min(axis=0)
        next_q = next_q[:, 0] - alpha * next_log_prob
        target_q = jax.lax.stop_gradient(rewards + (1.0 - dones) * gamma * next_q)

        # ALGO LOGIC: critic loss 0.5 * sum over critics of the MSE
        def critic_loss(params):
            q = critic.apply(params, obs, actions)[..., 0]
            return 0.5 * ((q - target_q[None]) ** 2).mean(axis=1).sum()

        # The gradients taken by layer, then raveled: one concatenation (a gradient taken of
        # the flat vector would be assembled layer by layer, a pass over it for each).
        q_loss, grads = jax.value_and_grad(critic_loss)(critic_tree(state["critic"]))
        grads = layouts["critic"].flat(grads)
        updates, critic_opt = optimizer.update(grads, state["critic_opt"])
        critic_params = optax.apply_updates(state["critic"], updates)

        # ALGO LOGIC: actor loss with the updated critics; its sample's log-probability is
        # also the entropy coefficient's (SB3 draws one sample for both)
        updated_critics = critic_tree(critic_params)

        def actor_loss(params):
            m, s = actor.apply(params, obs)
            pi, logp = _squashed_sample(m, s, pi_key)
            q_pi = critic.apply(updated_critics, obs, pi).min(axis=0)[:, 0]
            return (alpha * logp - q_pi).mean(), logp

        loss_and_grad = jax.value_and_grad(actor_loss, has_aux=True)
        (pi_loss, log_prob), grads = loss_and_grad(actor_tree(state["actor"]))
        grads = layouts["actor"].flat(grads)
        updates, actor_opt = optimizer.update(grads, state["actor_opt"])
        actor_params = optax.apply_updates(state["actor"], updates)

        # ALGO LOGIC: entropy coefficient loss, on the actor's sample before its update
        if learn_alpha:

            def alpha_loss(log_alpha):
                return -(log_alpha * jax.lax.stop_gradient(log_prob + target_entropy)).mean()

            grad = jax.grad(alpha_loss)(state["log_ent_coef"])
            updates, ent_opt = optimizer.update(grad, state["ent_coef_opt"])
            log_alpha = optax.apply_updates(state["log_ent_coef"], updates)
        else:
            ent_opt, log_alpha = state["ent_coef_opt"], state["log_ent_coef"]

        # ALGO LOGIC: Polyak averaging of the target critics (target_update_interval=1)
        target = optax.incremental_update(critic_params, state["critic_target"], tau)
        new_state = {
            "actor": actor_params,
            "critic": critic_params,
            "critic_target": target,
            "log_ent_coef": log_alpha,
            "actor_opt": actor_opt,
            "critic_opt": critic_opt,
            "ent_coef_opt": ent_opt,
        }
        return new_state, key, (pi_loss, q_loss, alpha)

    def train_all(state, keys, buffer, upper, n_steps, batch_size):
        def train_one(state, key, seed):
            # ALGO LOGIC: uniform with replacement over the filled part (SB3's sample)
            key, sample_key = jax.random.split(key)
            idx = jax.random.randint(sample_key, (n_steps, batch_size), 0, upper)
            batches = unpack(buffer[seed, idx])  # [n_steps, batch_size, ...] each

            def body(i, carry):
                state, key, _ = carry
                return gradient_step(state, key, tuple(b[i] for b in batches))

            zero = jnp.zeros((), jnp.float32)
            return jax.lax.fori_loop(0, n_steps, body, (state, key, (zero, zero, zero)))

        # A padding lane (see SeedBatchedSAC.lanes) trains on the last seed's transitions.
        lanes = jax.tree.leaves(state)[0].shape[0]
        seeds = jnp.minimum(jnp.arange(lanes), buffer.shape[0] - 1)
        return _over_seeds(train_one, *axis)(state, keys, seeds)

    statics = ("n_steps", "batch_size")
    # The state is not donated: aliasing it makes XLA copy the seed loop's outputs (measured:
    # +30 % on Case 3's training call).
    train = jax.jit(train_all, static_argnames=statics)

    @partial(jax.jit, static_argnames=statics, donate_argnames="buffer")
    def store_train(buffer, pos, row, state, keys, upper, n_steps, batch_size):
        buffer = put(buffer, pos, row)
        return buffer, *train_all(state, keys, buffer, upper, n_steps, batch_size)

    return SimpleNamespace(
        actor=actor,
        gradient_step=gradient_step,  # one seed's update, unjitted (bench/roofline.py)
        layouts=layouts,
        columns=bounds,
        init=init,
        act=act,
        store_act=store_act,
        store=store,
        predict=predict,
        predict_all=predict_all,
        train=train,
        store_train=store_train,
    )


class SeedBatchedSAC:
    """``n_seeds`` SACs (SB3's semantics) updated together; see the module docstring.

    The caller steps one env per seed in lockstep: ``actions = act(obs)``, step every env,
    ``store(obs, actions, rewards, next_obs, terminated, truncated)`` (``next_obs`` as
    ``env.step`` returned it, before any reset), and ``train()`` whenever :meth:`train_due`.
    All arrays have the seed axis first. The settings are SB3's SAC's (same names, same
    defaults); ``gradient_steps`` is the number of updates per :meth:`train` call (sbx_sac's
    ``updates_per_call``), which :meth:`train_due` schedules at SB3's update-to-data ratio.
    Learners with equal settings share their compiled functions.
    """

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        n_seeds: int,
        seeds: Sequence[int],
        *,
        gamma: float = 0.99,
        learning_rate: float = 3e-4,
        buffer_size: int = 1_000_000,
        batch_size: int = 256,
        learning_starts: int = 100,
        train_freq: int = 1,
        gradient_steps: int = 1,
        tau: float = 0.005,
        ent_coef: str | float = "auto",
        target_entropy: str | float = "auto",
        net_arch: Sequence[int] | dict[str, Sequence[int]] = (256, 256),
        activation_fn: Any = "relu",
        seed_axis: str = "vmap",
        lanes: int = 10,
    ) -> None:
        self.n_seeds = _positive_int(n_seeds, "n_seeds")
        require(
            seed_axis in ("vmap", "map"), "seed_axis", f"must be vmap or map, got {seed_axis!r}"
        )
        self.seed_axis = seed_axis
        self.lanes = _positive_int(lanes, "lanes", minimum=2)
        # The seeds' lanes in the jitted calls: with vmap the group is padded to a multiple of
        # ``lanes`` (copies of its last seed, whose results are dropped), so that every group
        # runs the same program.
        chunks = -(-self.n_seeds // self.lanes)
        self.n_lanes = chunks * self.lanes if seed_axis == "vmap" else self.n_seeds
        seeds = list(seeds) if isinstance(seeds, Sequence | np.ndarray) else [seeds]
        require(
            len(seeds) == self.n_seeds,
            "seeds",
            f"needs one seed per n_seeds ({self.n_seeds}), got {len(seeds)}",
        )
        self.seeds = tuple(_positive_int(s, "seeds", minimum=0) for s in seeds)
        require(len(set(self.seeds)) == len(self.seeds), "seeds", f"repeat: {list(self.seeds)}")
        require(
            isinstance(observation_space, spaces.Box),
            "observation_space",
            f"must be a Box, got {observation_space!r}",
        )
        require(
            isinstance(action_space, spaces.Box)
            and np.all(np.isfinite(action_space.low))
            and np.all(np.isfinite(action_space.high)),
            "action_space",
            f"must be a bounded Box, got {action_space!r}",
        )
        self.gamma = self._unit_float(gamma, "gamma", low_open=False)
        self.tau = self._unit_float(tau, "tau", low_open=True)
        require(
            isinstance(learning_rate, int | float) and learning_rate > 0,
            "learning_rate",
            f"must be a number > 0, got {learning_rate!r}",
        )
        self.learning_rate = float(learning_rate)
        self.buffer_size = _positive_int(buffer_size, "buffer_size")
        self.batch_size = _positive_int(batch_size, "batch_size")
        self.learning_starts = _positive_int(learning_starts, "learning_starts", minimum=0)
        self.train_freq = _positive_int(train_freq, "train_freq")
        self.gradient_steps = _positive_int(gradient_steps, "gradient_steps")
        self.learn_ent_coef, ent_coef_init = self._ent_coef(ent_coef)
        self.ent_coef = ent_coef
        self.observation_space = observation_space
        self.action_space = action_space
        self.obs_dim = int(np.prod(observation_space.shape))
        self.act_dim = int(np.prod(action_space.shape))
        if target_entropy == "auto":
            self.target_entropy = -float(self.act_dim)  # SB3: -prod(action_space.shape)
        else:
            require(
                isinstance(target_entropy, int | float) and not isinstance(target_entropy, bool),
                "target_entropy",
                f"must be 'auto' or a number, got {target_entropy!r}",
            )
            self.target_entropy = float(target_entropy)
        pi_arch, qf_arch = _net_arch(net_arch)
        self.net_arch = net_arch
        self.activation_fn = activation(activation_fn)
        self._activation_setting = activation_fn
        self._low = np.asarray(action_space.low, np.float32).reshape(-1)
        self._high = np.asarray(action_space.high, np.float32).reshape(-1)

        spec = _Spec(
            self.obs_dim,
            self.act_dim,
            pi_arch,
            qf_arch,
            self.activation_fn,
            tuple(float(x) for x in self._low),
            tuple(float(x) for x in self._high),
            self.gamma,
            self.tau,
            self.target_entropy,
            self.learn_ent_coef,
            float(np.log(ent_coef_init)),
            self.learning_rate,
            seed_axis,
            self.lanes if seed_axis == "vmap" else 1,
        )
        self._fn = _functions(spec)

        keys = jnp.stack([jax.random.PRNGKey(s) for s in self._padded(self.seeds)])
        self._state, self._keys = self._fn.init(keys)
        # What checkpoints hold: the state with its flat vectors as flax trees (its leaves).
        self._tree_state = jax.eval_shape(self._as_trees, self._state)
        width = max(b for _, b in self._fn.columns.values())
        self._buffer = jnp.zeros((self.n_seeds, self.buffer_size, width), jnp.float32)
        # The last stored transition, not yet in the buffer: (row, position). The next jitted
        # call (act or train) writes it, so that a lockstep step costs one call.
        self._pending: tuple[np.ndarray, int] | None = None
        self.pos = 0
        self.full = False
        self.num_timesteps = np.zeros(self.n_seeds, np.int64)
        self.n_updates = 0

    # ----------------------------------------------------------------- settings

    @staticmethod
    def _unit_float(value: Any, field: str, low_open: bool) -> float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        ok = ok and (0 < value <= 1 if low_open else 0 <= value <= 1)
        require(ok, field, f"must be a number in {'(0' if low_open else '[0'}, 1], got {value!r}")
        return float(value)

    @staticmethod
    def _ent_coef(value: Any) -> tuple[bool, float]:
        """(learned?, initial α) for SB3's ``ent_coef``: 'auto', 'auto_<init>' or a float."""
        if isinstance(value, str) and value.startswith("auto"):
            init = 1.0
            if "_" in value:
                try:
                    init = float(value.split("_", 1)[1])
                except ValueError:
                    init = -1.0
            require(init > 0, "ent_coef", f"'auto_<init>' needs an init > 0, got {value!r}")
            return True, init
        ok = isinstance(value, int | float) and not isinstance(value, bool) and value > 0
        require(ok, "ent_coef", f"must be 'auto', 'auto_<init>' or a number > 0, got {value!r}")
        return False, float(value)

    # ----------------------------------------------------------------- acting

    def _random_mask(self) -> np.ndarray:
        return self.num_timesteps < self.learning_starts

    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """One action per seed (``[n_seeds, *action_shape]``, in the env's bounds), uniform for
        the seeds whose step count is below ``learning_starts``; one jitted call, which also
        writes the transition stored last."""
        obs = np.asarray(obs, np.float32).reshape(self.n_seeds, self.obs_dim)
        args = (self._state["actor"], self._keys["act"], *self._padded(obs, self._random_mask()))
        if self._pending is None:
            actions, self._keys["act"] = self._fn.act(*args, deterministic)
        else:
            (row, pos), self._pending = self._pending, None
            self._buffer, actions, self._keys["act"] = self._fn.store_act(
                self._buffer, pos, row, *args, deterministic
            )
        actions = np.asarray(actions)[: self.n_seeds]
        return actions.reshape(self.n_seeds, *self.action_space.shape)

    def _padded(self, *arrays: Any) -> Any:
        """Arrays of one entry per seed, padded to the learner's lanes (copies of the last)."""
        pad = self.n_lanes - self.n_seeds
        out = tuple(np.concatenate([a, np.repeat(a[-1:], pad, 0)]) if pad else a for a in arrays)
        return out if len(out) > 1 else out[0]

    def predict_seed(
        self, i: int, obs: np.ndarray, deterministic: bool = True
    ) -> tuple[np.ndarray, None]:
        """Seed ``i``'s policy on a batch of observations (SB3's ``predict``); the batch is
        padded to a power of two so that shrinking evaluation batches compile few shapes."""
        obs = np.asarray(obs, np.float32)
        single = obs.shape == self.observation_space.shape
        obs = obs.reshape(-1, self.obs_dim)
        n = obs.shape[0]
        padded = 1 << (n - 1).bit_length()
        obs = np.concatenate([obs, np.repeat(obs[:1], padded - n, axis=0)])
        key = self._keys["eval"][i]
        actions, key = self._fn.predict(self._state["actor"], i, key, obs, deterministic)
        if not deterministic:
            self._keys["eval"] = self._keys["eval"].at[i].set(key)
        actions = np.asarray(actions)[:n].reshape(n, *self.action_space.shape)
        return (actions[0] if single else actions), None

    def predict_all(
        self, obs: np.ndarray, deterministic: bool = True, acting: np.ndarray | None = None
    ) -> np.ndarray:
        """Every seed's policy on its own batch of observations, ``[n_seeds, batch, *obs]`` →
        ``[n_seeds, batch, *action]``, in one jitted call (a seed group's evaluation). Each seed
        draws its noise from its evaluation key, as :meth:`predict_seed` does; only the seeds
        that are ``acting`` (default: all) use up random numbers, so that a seed draws the same
        numbers whatever the other seeds of its group do."""
        obs = np.asarray(obs, np.float32)
        n_batch = obs.shape[1]
        obs = obs.reshape(self.n_seeds, n_batch, self.obs_dim)
        acting = np.ones(self.n_seeds, bool) if acting is None else np.asarray(acting, bool)
        obs, acting = self._padded(obs, acting)
        actions, keys = self._fn.predict_all(
            self._state["actor"], self._keys["eval"], obs, acting, deterministic
        )
        if not deterministic:
            self._keys["eval"] = keys
        actions = np.asarray(actions)[: self.n_seeds]
        return actions.reshape(self.n_seeds, n_batch, *self.action_space.shape)

    def seed_view(self, i: int) -> SeedView:
        """Seed ``i`` as an object with SB3's ``predict`` (what ``Evaluator.evaluate`` calls)."""
        require(0 <= i < self.n_seeds, "i", f"must be in [0, {self.n_seeds}), got {i}")
        return SeedView(self, i)

    # ----------------------------------------------------------------- data

    def store(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
        truncated: np.ndarray,
    ) -> None:
        """One transition per seed. ``next_obs`` is what ``env.step`` returned (for an episode
        that ended, its final observation); ``done = terminated``, so a truncated episode is
        bootstrapped (SB3's ``handle_timeout_termination``). Counts one env step per seed.

        The transition reaches the replay buffer with the next :meth:`act` or :meth:`train`
        (their jitted call writes it), or before anything reads the buffer."""
        del truncated  # only for SB3's signature: a time-out is not a terminal state
        n, columns = self.n_seeds, self._fn.columns
        actions = np.asarray(actions, np.float32).reshape(n, self.act_dim)
        # ALGO LOGIC: actions stored in [-1, 1] (SB3's scale_action)
        scaled = 2.0 * (actions - self._low) / (self._high - self._low) - 1.0
        row = np.empty((n, self._buffer.shape[-1]), np.float32)
        values = {
            "observations": np.asarray(obs, np.float32).reshape(n, self.obs_dim),
            "actions": np.clip(scaled, -1.0, 1.0),
            "rewards": np.asarray(rewards, np.float32).reshape(n, 1),
            "next_observations": np.asarray(next_obs, np.float32).reshape(n, self.obs_dim),
            "dones": np.asarray(terminated, np.float32).reshape(n, 1),
        }
        for name, (a, b) in columns.items():
            row[:, a:b] = values[name]
        self._flush()
        self._pending = (row, self.pos)
        self.pos = (self.pos + 1) % self.buffer_size
        self.full = self.full or self.pos == 0
        self.num_timesteps += 1

    def _flush(self) -> None:
        """Write the pending transition into the buffer (a jitted call of its own)."""
        if self._pending is not None:
            (row, pos), self._pending = self._pending, None
            self._buffer = self._fn.store(self._buffer, pos, row)

    def _copy_columns(self, index: Any = ()) -> dict[str, np.ndarray]:
        """SB3's buffer arrays, copied out of ``buffer[index]`` (rewards and dones without
        their last axis). The numpy view copied from dies here: while one lives, the next call
        cannot write the buffer in place, and JAX copies it."""
        self._flush()
        rows = np.asarray(self._buffer)[index]
        out = {}
        for name, (a, b) in self._fn.columns.items():
            part = rows[..., a:b]
            out[name] = np.array(part[..., 0] if name in _SCALAR_COLUMNS else part)
        return out

    @property
    def buffers(self) -> dict[str, np.ndarray]:
        """Copies of the replay buffers, by SB3's names: ``observations``, ``actions`` (in
        [-1, 1]), ``rewards``, ``next_observations``, ``dones``, each ``[n_seeds,
        buffer_size, ...]``."""
        return self._copy_columns()

    @property
    def buffer_fill(self) -> int:
        """Transitions held per seed."""
        return self.buffer_size if self.full else self.pos

    def train_due(self) -> bool:
        """Whether to :meth:`train` after the step just stored: SB3's schedule, one gradient
        step per ``train_freq`` steps once past ``learning_starts``, taken ``gradient_steps`` at
        a time (every ``gradient_steps * train_freq`` steps). The seeds step in lockstep:
        seed 0's count stands for all."""
        t = int(self.num_timesteps[0])
        return t > self.learning_starts and t % (self.train_freq * self.gradient_steps) == 0

    # ----------------------------------------------------------------- training

    def train(self, n_gradient_steps: int | None = None) -> dict[str, np.ndarray]:
        """``n_gradient_steps`` (default ``gradient_steps``) SAC updates of every seed in one
        jitted call, each seed on its own minibatches, drawn and gathered inside the call.
        Returns the last step's per-seed ``actor_loss``, ``critic_loss`` and ``ent_coef``."""
        k = self.gradient_steps if n_gradient_steps is None else n_gradient_steps
        k = _positive_int(k, "n_gradient_steps")
        require(self.buffer_fill > 0, "train", "needs at least one stored transition")
        args = (self._state, self._keys["train"])
        sizes = {"upper": self.buffer_fill, "n_steps": k, "batch_size": self.batch_size}
        if self._pending is None:
            out = self._fn.train(*args, self._buffer, **sizes)
        else:
            (row, pos), self._pending = self._pending, None
            self._buffer, *out = self._fn.store_train(self._buffer, pos, row, *args, **sizes)
        self._state, self._keys["train"], (pi_loss, q_loss, alpha) = out
        self.n_updates += k
        n = self.n_seeds
        return {
            "actor_loss": np.asarray(pi_loss)[:n],
            "critic_loss": np.asarray(q_loss)[:n],
            "ent_coef": np.asarray(alpha)[:n],
        }

    # ----------------------------------------------------------------- state

    def _as_trees(self, state: dict[str, Any]) -> dict[str, Any]:
        return _convert_state(state, self._fn.layouts, to_tree=True)

    def params(self, i: int | None = None) -> dict[str, Any]:
        """The networks, α and optimiser states as numpy (seed ``i``'s, or stacked), in flax's
        trees (``params["actor"]["params"]["_Linear_0"]["Dense_0"]["kernel"]``)."""
        n = self.n_seeds
        state = self._as_trees(jax.tree.map(lambda x: np.array(x[:n]), self._state))
        return state if i is None else jax.tree.map(lambda x: x[i], state)

    def state_dict(self) -> dict[str, np.ndarray]:
        """Everything that changes, as flat numpy arrays (``np.savez`` takes it as it is)."""
        return self._state_dict(slice(None), self.buffer_size)

    def _state_dict(self, seeds: slice, fill: int) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for j, leaf in enumerate(jax.tree.leaves(self.params())):
            out[f"state/{j:04d}"] = leaf[seeds]
        for name, key in self._keys.items():
            out[f"keys/{name}"] = np.array(key)[: self.n_seeds][seeds]
        for name, array in self._copy_columns((seeds, slice(fill))).items():
            out[f"buffers/{name}"] = array
        out["pos"] = np.asarray(self.pos)
        out["full"] = np.asarray(self.full)
        out["num_timesteps"] = self.num_timesteps[seeds].copy()
        out["n_updates"] = np.asarray(self.n_updates)
        out["seeds"] = np.asarray(self.seeds)[seeds]
        return out

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore :meth:`state_dict`'s output (into a learner made with the same settings)."""
        seeds = tuple(int(s) for s in np.asarray(state["seeds"]))
        require(seeds == self.seeds, "seeds", f"state has {list(seeds)}, learner {self.seeds}")
        leaves, treedef = jax.tree.flatten(self._tree_state)
        new = [np.asarray(state[f"state/{j:04d}"]) for j in range(len(leaves))]
        for old, leaf in zip(leaves, new, strict=True):
            shape = (self.n_seeds, *old.shape[1:])
            require(leaf.shape == shape, "state", f"shape {leaf.shape}, expected {shape}")
        flat = _convert_state(jax.tree.unflatten(treedef, new), self._fn.layouts, to_tree=False)
        self._state = jax.tree.map(lambda x: jnp.asarray(self._padded(x)), flat)
        self._keys = {
            name: jnp.asarray(self._padded(np.asarray(state[f"keys/{name}"])))
            for name in self._keys
        }
        rows = np.empty(self._buffer.shape, np.float32)
        for name, (a, b) in self._fn.columns.items():
            loaded = np.asarray(state[f"buffers/{name}"])
            if name in _SCALAR_COLUMNS:
                loaded = loaded[..., None]
            require(
                loaded.shape == rows[..., a:b].shape, "buffer_size", f"state has {loaded.shape}"
            )
            rows[..., a:b] = loaded
        self._pending = None
        self._buffer = jnp.asarray(rows)
        self.pos = int(state["pos"])
        self.full = bool(state["full"])
        self.num_timesteps = np.asarray(state["num_timesteps"], np.int64).copy()
        self.n_updates = int(state["n_updates"])

    def seed_state_dict(self, i: int) -> dict[str, np.ndarray]:
        """Seed ``i``'s part of :meth:`state_dict`: the state of a learner of that one seed.

        Only the filled part of its replay buffer is kept (a checkpoint early in a run is
        small); :meth:`load_seed_state_dicts` puts the rest back as zeros.
        """
        require(0 <= i < self.n_seeds, "i", f"must be in [0, {self.n_seeds}), got {i}")
        return self._state_dict(slice(i, i + 1), self.buffer_fill)

    def load_seed_state_dicts(self, states: Sequence[dict[str, np.ndarray]]) -> None:
        """Restore the group from one :meth:`seed_state_dict` per seed, in the group's order
        (each saved alone or in any group of the same settings, at the same step)."""
        require(
            len(states) == self.n_seeds,
            "states",
            f"needs one state per seed ({self.n_seeds}), got {len(states)}",
        )
        for name in ("pos", "full", "n_updates"):
            values = {int(np.asarray(s[name])) for s in states}
            require(len(values) == 1, "states", f"the seeds' {name} differ: {sorted(values)}")
        stacked: dict[str, np.ndarray] = {}
        for name in states[0]:
            if name in ("pos", "full", "n_updates"):
                stacked[name] = np.asarray(states[0][name])
            elif name.startswith("buffers/"):
                parts = [np.asarray(s[name]) for s in states]
                array = np.concatenate(parts)
                pad = self.buffer_size - array.shape[1]
                require(pad >= 0, "buffer_size", f"state holds {array.shape[1]} transitions")
                stacked[name] = np.pad(array, [(0, 0), (0, pad)] + [(0, 0)] * (array.ndim - 2))
            else:
                stacked[name] = np.concatenate([np.asarray(s[name]) for s in states])
        self.load_state_dict(stacked)

    def save_sb3(self, i: int, path: str | Path, env: Any, activation_fn: Any = None) -> None:
        """Seed ``i`` as stable-baselines3's ``SAC.save`` writes a model without its replay
        buffer (a run's ``policy.zip``): its actor, critics, targets and α in an SB3 SAC of the
        same settings, so that ``SAC.load`` and every tool that reads a run's policy read it.
        ``activation_fn`` is the torch class of the networks' activation (by default the one
        the learner was given, when it was a torch class or its name). The Adam states are not
        carried over (a checkpoint holds them)."""
        import torch
        from stable_baselines3 import SAC

        if activation_fn is None:
            activation_fn = _torch_activation(self._activation_setting)

        params = self.params(i)
        model = SAC(
            "MlpPolicy",
            env,
            learning_rate=self.learning_rate,
            buffer_size=1,  # not saved; the real size is recorded below
            learning_starts=self.learning_starts,
            batch_size=self.batch_size,
            tau=self.tau,
            gamma=self.gamma,
            train_freq=self.train_freq,
            ent_coef=self.ent_coef,
            target_entropy=self.target_entropy,
            policy_kwargs={"net_arch": self.net_arch, "activation_fn": activation_fn},
            device="cpu",
            seed=self.seeds[i],
        )
        model.buffer_size = self.buffer_size

        def linears(module: torch.nn.Module) -> list[torch.nn.Linear]:
            return [m for m in module.modules() if isinstance(m, torch.nn.Linear)]

        def copy(tree: dict[str, Any], layers: list[torch.nn.Linear]) -> None:
            for k, layer in enumerate(layers):
                dense = tree["params"][f"_Linear_{k}"]["Dense_0"]
                layer.weight.copy_(torch.tensor(np.asarray(dense["kernel"]).T))
                layer.bias.copy_(torch.tensor(np.asarray(dense["bias"])))

        actor = model.actor
        with torch.no_grad():
            copy(params["actor"], [*linears(actor.latent_pi), actor.mu, actor.log_std])
            for name in ("critic", "critic_target"):
                critic = getattr(model, name)
                copy(params[name], [m for q in critic.q_networks for m in linears(q)])
            if self.learn_ent_coef:
                model.log_ent_coef.fill_(float(params["log_ent_coef"]))
        model.num_timesteps = int(self.num_timesteps[i])
        model._n_updates = self.n_updates
        model.save(path, exclude=["replay_buffer"])

    def save(self, path: str | Path) -> None:
        """:meth:`state_dict` to an ``.npz`` file."""
        with open(path, "wb") as f:
            np.savez(f, **self.state_dict())

    def load(self, path: str | Path) -> None:
        with np.load(path) as data:
            self.load_state_dict({name: data[name] for name in data.files})


def from_policy_kwargs(
    observation_space: spaces.Box,
    action_space: spaces.Box,
    n_seeds: int,
    seeds: Sequence[int],
    *,
    policy_kwargs: dict[str, Any] | None = None,
    **settings: Any,
) -> SeedBatchedSAC:
    """A :class:`SeedBatchedSAC` with its networks named as SB3 names them, ``policy_kwargs``
    (``net_arch``, ``activation_fn``), the form ``learner=sac``'s config has them in."""
    kwargs = dict(policy_kwargs or {})
    unknown = sorted(set(kwargs) - {"net_arch", "activation_fn"})
    require(not unknown, "policy_kwargs", f"takes net_arch and activation_fn, got {unknown}")
    return SeedBatchedSAC(observation_space, action_space, n_seeds, seeds, **kwargs, **settings)


class SeedView:
    """One seed of a :class:`SeedBatchedSAC`, with SB3's ``predict`` signature."""

    def __init__(self, learner: SeedBatchedSAC, i: int) -> None:
        self.learner = learner
        self.i = i
        self.observation_space = learner.observation_space
        self.action_space = learner.action_space

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, None]:
        del state, episode_start
        return self.learner.predict_seed(self.i, observation, deterministic)
