"""One lockstep step of a seed group: every seed acts, steps and stores its transition at once.

The step SB3's ``collect_rollouts`` takes for one env, for all seeds in one learner call. Written
once, here, and used wherever seeds are stepped in lockstep: the app's group
(:mod:`rmsprl.loop.seed_group`), the benches (``bench/seed_group.py``,
``bench/learner_equivalence.py``) and the learner's tests. What comes around it (the iteration's
end, when to train) is the caller's: the app ends an iteration between storing and training, as
SB3's callback does.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

import numpy as np


class SeedEnvs(Protocol):
    """The seeds' envs, stepped together (:class:`rmsprl.loop.lockstep.LockstepEnvs`)."""

    obs: np.ndarray
    """``[n_seeds, *obs]``: what each seed acts on next (an ended episode already reset)."""

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(next_obs, rewards, terminated, truncated)``, an ended episode's final observation
        in ``next_obs``."""
        ...


class Transitions(NamedTuple):
    """One step's transitions, one row per seed, as the learner stored them."""

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray


def _no_lap(part: str) -> None:
    pass


def collect_step(learner: Any, envs: SeedEnvs, lap: Callable[[str], None] = _no_lap) -> Transitions:
    """Every seed of ``learner`` (:class:`rmsprl.learners.batched_sac.SeedBatchedSAC`) acts on
    ``envs.obs``, its env steps (an episode that ends is reset at once) and the transition is
    stored, an ended episode's with its final observation (SB3's ``terminal_observation``).

    ``lap(part)`` is called as each part ends (``act``, ``env``, ``store``): a bench's clock.
    """
    # ALGO LOGIC: one SAC step per seed (SB3's collect_rollouts), all in one call
    obs = envs.obs.copy()
    actions = learner.act(obs)
    lap("act")
    next_obs, rewards, terminated, truncated = envs.step(actions)
    lap("env")
    learner.store(obs, actions, rewards, next_obs, terminated, truncated)
    lap("store")
    return Transitions(obs, actions, rewards, next_obs, terminated, truncated)
