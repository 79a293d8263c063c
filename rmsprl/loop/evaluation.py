"""Evaluation on a fixed, seeded set of target contexts (SPEC §5)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

from rmsprl import limits
from rmsprl.distributions import GaussianContextDistribution
from rmsprl.envs.batch import env_batch
from rmsprl.errors import ConfigError, require


def evaluation_contexts(
    target: GaussianContextDistribution, context_space: gym.spaces.Box, episodes: int, seed: int
) -> np.ndarray:
    """The fixed evaluation contexts: ``episodes`` draws from ``target``, truncated to the
    bounds, with ``seed`` (the same set for every method and seed, and for ``rmsprl-play``)."""
    rng = np.random.default_rng(seed)
    return target.sample(rng, episodes, context_space.low, context_space.high)


class Evaluator:
    """Runs one episode per fixed target context and reports success rate and discounted return.

    The contexts are drawn once from the target (truncated to the bounds) with ``seed``, so
    every method and every seed is evaluated on the same set. The envs are built once and
    stepped together (:func:`evaluate_together`), so the policy runs one batched forward pass
    per time step.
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
        self.contexts = evaluation_contexts(target, context_space, episodes, seed)
        self.envs = [make_env() for _ in range(episodes)]
        self.seed = seed
        self.gamma = gamma
        self.deterministic = deterministic

    def evaluate(self, learner: BaseAlgorithm) -> dict[str, float]:
        """``eval_success`` (share of episodes whose RM reached its goal) and ``eval_return``."""

        def act(obs: np.ndarray, active: np.ndarray) -> np.ndarray:
            # Only the episodes still running: the policy's batch shrinks as they end.
            actions = np.zeros((1, len(self.envs), *self.envs[0].action_space.shape))
            idx = np.flatnonzero(active[0])
            actions[0, idx] = learner.predict(obs[0, idx], deterministic=self.deterministic)[0]
            return actions

        return evaluate_together([self], act)[0]

    @property
    def reset_seeds(self) -> list[int]:
        """Each env's reset seed. Reseeded every time: each evaluation starts from the same
        initial states, and no env state carries over from one evaluation to the next."""
        return [self.seed + i for i in range(len(self.envs))]

    def close(self) -> None:
        for env in self.envs:
            env.close()


def evaluate_together(
    evaluators: Sequence[Evaluator], act: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> list[dict[str, float]]:
    """Run the evaluations of several policies at once (a seed group's: one per seed).

    ``act(obs, active)`` gets every evaluator's observations, ``[n_evaluators, episodes, *obs]``,
    and which episodes still run, ``[n_evaluators, episodes]``, and returns the actions in the
    same layout (those of finished episodes are ignored): one policy call per time step for all.
    Every evaluator's episodes are stepped as one batch (:func:`rmsprl.envs.batch.env_batch`:
    as arrays where the env has a vectorised batch, the two-door grid's).
    """
    require(
        len({len(e.envs) for e in evaluators}) == 1,
        "evaluators",
        "must all run the same number of episodes",
    )
    batch = env_batch([env for e in evaluators for env in e.envs])
    seeds = [seed for e in evaluators for seed in e.reset_seeds]
    obs = batch.reset(seeds, np.concatenate([e.contexts for e in evaluators]))
    n, episodes = len(evaluators), len(evaluators[0].envs)
    obs = obs.reshape(n, episodes, *obs.shape[1:])
    active = np.ones((n, episodes), dtype=bool)
    returns = np.zeros((n, episodes))
    success = np.zeros((n, episodes), dtype=bool)
    discount = [1.0] * n  # Python floats, as the single-policy evaluation always had them
    while active.any():
        actions = np.asarray(act(obs, active))
        step = batch.step(actions.reshape(n * episodes, *actions.shape[2:]), active.reshape(-1))
        rewards = step.rewards.reshape(n, episodes)
        returns[active] += (np.asarray(discount)[:, None] * rewards)[active]
        obs[active] = step.obs.reshape(obs.shape)[active]
        ended = active & (step.terminated | step.truncated).reshape(n, episodes)
        success[ended] = step.success.reshape(n, episodes)[ended]
        active &= ~ended
        discount = [d * e.gamma for d, e in zip(discount, evaluators, strict=True)]
    return [
        {"eval_success": float(s.mean()), "eval_return": float(r.mean())}
        for s, r in zip(success, returns, strict=True)
    ]
