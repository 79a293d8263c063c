"""The seed-batched SAC's compiled functions: one jitted action call and one jitted training
call for all seeds (SB3's ``SAC.train`` per seed, its replay buffer's draws inside), and the
flat layout the learner keeps each network and Adam moment in."""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from types import SimpleNamespace
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from rmsprl.learners.batched_sac.networks import _Actor, _Critics, _squashed_sample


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
