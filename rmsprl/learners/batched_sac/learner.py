"""The seed-batched SAC's façade: :class:`SeedBatchedSAC` (SB3's SAC settings, the replay
buffer, the schedule, state and checkpoints), one seed's view and the config's constructor."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from rmsprl.errors import require
from rmsprl.learners.batched_sac import export
from rmsprl.learners.batched_sac.networks import _net_arch, _positive_int, activation
from rmsprl.learners.batched_sac.update import _convert_state, _functions, _Spec

log = logging.getLogger("rmsprl.learners.batched_sac")

# The replay buffer's columns of one value, whose arrays SB3 keeps without a last axis.
_SCALAR_COLUMNS = frozenset({"rewards", "dones"})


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
        export.save_sb3(self, i, path, env, activation_fn)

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
