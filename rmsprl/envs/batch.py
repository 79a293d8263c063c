"""Many copies of one env stepped together: what an evaluation steps (``evaluate_together``).

An :class:`EnvBatch` holds ``n`` envs of one config, resets them to given contexts and steps
the ones still running, all at once. :func:`env_batch` picks how: a vectorised batch where
the env has one (:data:`VECTORISED`, keyed by the unwrapped env's class; ``rmsprl.envs``
registers the two-door grid's, :mod:`rmsprl.envs.two_door_batch`), and where the wrappers
around it are only those Gymnasium's ``make`` and the reward machine add; otherwise
:class:`PythonEnvBatch`, which steps each env as Gymnasium does. A vectorised batch's
transitions equal its envs' (``tests/test_env_batch.py`` checks them over scripted and random
actions).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit

from rmsprl.reward_machines import RewardMachineWrapper


@dataclass
class BatchStep:
    """One step of a batch: per env, what ``env.step`` returns (``success`` from its info).
    Entries of envs that did not step are meaningless."""

    obs: np.ndarray
    rewards: np.ndarray  # float64
    terminated: np.ndarray  # bool
    truncated: np.ndarray  # bool
    success: np.ndarray  # bool
    rm_transitions: np.ndarray  # [n, 2]: each env's RM transition (q, q')


class EnvBatch(Protocol):
    """``n`` envs of one config, stepped together."""

    n: int

    def reset(self, seeds: Sequence[int], contexts: np.ndarray) -> np.ndarray:
        """Env ``i`` reset with ``seed=seeds[i]`` to ``contexts[i]``; the observations."""

    def step(self, actions: np.ndarray, active: np.ndarray) -> BatchStep:
        """The envs where ``active`` is true take their action of ``actions``."""

    def reset_envs(self, indices: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        """The envs of ``indices`` reset to ``contexts`` (without a seed); their observations."""


class PythonEnvBatch:
    """The envs themselves, stepped one after another."""

    def __init__(self, envs: Sequence[gym.Env]) -> None:
        self.envs = list(envs)
        self.n = len(self.envs)

    def reset(self, seeds: Sequence[int], contexts: np.ndarray) -> np.ndarray:
        return np.stack(
            [
                env.reset(seed=int(seed), options={"context": c})[0]
                for env, seed, c in zip(self.envs, seeds, contexts, strict=True)
            ]
        )

    def step(self, actions: np.ndarray, active: np.ndarray) -> BatchStep:
        obs = np.zeros((self.n, *self.envs[0].observation_space.shape), np.float32)
        rewards = np.zeros(self.n)
        flags = np.zeros((3, self.n), dtype=bool)
        transitions = np.zeros((self.n, 2), dtype=np.int64)
        for i in np.flatnonzero(active):
            obs[i], rewards[i], flags[0, i], flags[1, i], info = self.envs[i].step(actions[i])
            flags[2, i] = bool(info["success"])
            transitions[i] = info["rm_transition"]
        return BatchStep(obs, rewards, *flags, transitions)

    def reset_envs(self, indices: np.ndarray, contexts: np.ndarray) -> np.ndarray:
        envs = [self.envs[i] for i in indices]
        return np.stack(
            [env.reset(options={"context": c})[0] for env, c in zip(envs, contexts, strict=True)]
        )


# The wrappers gymnasium.make puts around an env of this package (TimeLimit outermost), besides
# the reward machine's: a vectorised batch stands for an env chain made only of these.
MAKE_WRAPPERS = (TimeLimit, OrderEnforcing, PassiveEnvChecker)


@dataclass(frozen=True)
class EnvChain:
    """What a vectorised batch needs of an env made by ``gymnasium.make``."""

    base: gym.Env  # the unwrapped env
    machine_wrapper: RewardMachineWrapper
    time_limit: TimeLimit | None

    @property
    def max_episode_steps(self) -> int | None:
        return None if self.time_limit is None else int(self.time_limit._max_episode_steps)


def env_chain(env: gym.Env) -> EnvChain | None:
    """``env``'s parts, if it is Gymnasium's wrappers around a reward machine around the
    unwrapped env; None for any other chain (a wrapper a batch would not know)."""
    time_limit, outer = None, env
    while isinstance(outer, MAKE_WRAPPERS):
        if isinstance(outer, TimeLimit):
            if outer is not env:
                return None
            time_limit = outer
        outer = outer.env
    if not isinstance(outer, RewardMachineWrapper) or isinstance(outer.env, gym.Wrapper):
        return None
    return EnvChain(outer.env, outer, time_limit)


# Unwrapped env class → the vectorised batch of its chains (None where it cannot stand for
# them: their configs differ). Filled by rmsprl.envs.
VECTORISED: dict[type, Callable[[Sequence[EnvChain]], EnvBatch | None]] = {}


def vectorised_batch(envs: Sequence[gym.Env]) -> EnvBatch | None:
    """The vectorised batch of ``envs`` where :data:`VECTORISED` has their env and every chain
    is one it stands for, else None."""
    chains = [env_chain(env) for env in envs]
    if chains and all(c is not None for c in chains):
        kinds = {type(c.base) for c in chains}
        if len(kinds) == 1 and (make := VECTORISED.get(kinds.pop())) is not None:
            return make(chains)
    return None


def env_batch(envs: Sequence[gym.Env]) -> EnvBatch:
    """A batch of ``envs``: :func:`vectorised_batch`, else :class:`PythonEnvBatch`."""
    batch = vectorised_batch(envs)
    return PythonEnvBatch(envs) if batch is None else batch
