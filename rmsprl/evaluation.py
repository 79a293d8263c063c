"""Evaluation on a fixed, seeded set of target contexts (SPEC §5)."""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

from rmsprl import limits
from rmsprl.distributions import GaussianContextDistribution
from rmsprl.errors import ConfigError


class Evaluator:
    """Runs one episode per fixed target context and reports success rate and discounted return.

    The contexts are drawn once from the target (truncated to the bounds) with ``seed``, so
    every method and every seed is evaluated on the same set. The envs are built once and
    stepped together, so the policy runs one batched forward pass per time step.
    """

    def __init__(
        self,
        make_env: Callable[[], gym.Env],
        target: GaussianContextDistribution,
        context_space: gym.spaces.Box,
        gamma: float,
        episodes: int,
        seed: int,
        deterministic: bool = False,
    ) -> None:
        if not isinstance(episodes, int) or episodes < 1:
            raise ConfigError("episodes", f"must be an integer >= 1, got {episodes!r}")
        if episodes > limits.MAX_EVAL_EPISODES:  # before the contexts and envs are made
            raise ConfigError(
                "episodes", f"must be an integer <= {limits.MAX_EVAL_EPISODES}, got {episodes}"
            )
        rng = np.random.default_rng(seed)
        self.contexts = target.sample(rng, episodes, context_space.low, context_space.high)
        self.envs = [make_env() for _ in range(episodes)]
        self.seed = seed
        self.gamma = gamma
        self.deterministic = deterministic

    def evaluate(self, learner: BaseAlgorithm) -> dict[str, float]:
        """``eval_success`` (share of episodes whose RM reached its goal) and ``eval_return``."""
        n = len(self.envs)
        # Reseeded every time: each evaluation starts from the same initial states, and no env
        # state carries over from one evaluation to the next.
        obs = np.stack(
            [
                env.reset(seed=self.seed + i, options={"context": c})[0]
                for i, (env, c) in enumerate(zip(self.envs, self.contexts, strict=True))
            ]
        )
        active = np.ones(n, dtype=bool)
        returns = np.zeros(n)
        success = np.zeros(n, dtype=bool)
        discount = 1.0
        while active.any():
            idx = np.flatnonzero(active)
            actions, _ = learner.predict(obs[idx], deterministic=self.deterministic)
            for i, action in zip(idx, actions, strict=True):
                next_obs, reward, terminated, truncated, info = self.envs[i].step(action)
                returns[i] += discount * reward
                obs[i] = next_obs
                if terminated or truncated:
                    active[i] = False
                    success[i] = bool(info["success"])
            discount *= self.gamma
        return {"eval_success": float(success.mean()), "eval_return": float(returns.mean())}

    def close(self) -> None:
        for env in self.envs:
            env.close()
