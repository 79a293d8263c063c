"""The teacher interface: draw a context, learn from an iteration's episodes, save and load."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from rmsprl.distributions import GaussianContextDistribution
from rmsprl.errors import ConfigError
from rmsprl.reward_machines import ContextMapping
from rmsprl.teachers.episodes import Episode


class Teacher(ABC):
    """Chooses the contexts the learner trains on.

    Every teacher is built with the same runtime keywords, which only the environment and the
    run know: ``context_space`` (the bounds every context must stay in), ``mapping`` (the
    reward-machine-context mapping F of the env) and ``seed``. Its own hyperparameters come
    from its config file.
    """

    def __init__(self, *, context_space: gym.spaces.Box, mapping: ContextMapping, seed: int):
        self.context_space = context_space
        self.mapping = mapping
        self.low = np.asarray(context_space.low, dtype=np.float64)
        self.high = np.asarray(context_space.high, dtype=np.float64)
        self.rng = np.random.default_rng(seed)

    @property
    def context_dim(self) -> int:
        return self.low.size

    @abstractmethod
    def sample(self) -> np.ndarray:
        """One context for the next training episode, inside the context bounds."""

    def on_episode_end(self, episode: Episode) -> None:  # noqa: B027  (optional hook)
        """Called as each training episode finishes, for teachers that adapt within an iteration."""

    @abstractmethod
    def update(self, episodes: Sequence[Episode]) -> dict[str, float]:
        """Learn from the episodes that finished in one iteration; return the update's metrics."""

    # Names of the diagnostics ``update`` returns: extra columns of ``metrics.csv`` (a class's
    # own, so that a tuning study can check its metric before any trial).
    extra_metrics: ClassVar[tuple[str, ...]] = ()

    def extra_metric_names(self) -> list[str]:
        """Names of the diagnostics ``update`` returns: extra columns of ``metrics.csv``."""
        return list(self.extra_metrics)

    @abstractmethod
    def metrics(self) -> dict[str, float]:
        """The current distribution's metrics (``teacher_mean_<i>``, ``kl_to_target``, …)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly where this teacher is (JSON-serialisable)."""
        return {"rng": self.rng.bit_generator.state}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.rng.bit_generator.state = state["rng"]

    def _check_in_bounds(self, field: str, distribution: GaussianContextDistribution) -> None:
        """Refuse a distribution whose dimension or mean does not fit the context space."""
        if distribution.dim != self.context_dim:
            raise ConfigError(
                field,
                f"has {distribution.dim} coordinates; the context space has {self.context_dim}",
            )
        if np.any(distribution.mean < self.low) or np.any(distribution.mean > self.high):
            raise ConfigError(
                f"{field}.mean",
                f"{distribution.mean.tolist()} lies outside the context bounds "
                f"{self.low.tolist()} .. {self.high.tolist()}",
            )


def distribution_metrics(
    distribution: GaussianContextDistribution, target: GaussianContextDistribution
) -> dict[str, float]:
    """Per-coordinate mean and std of ``distribution`` and its KL to the target."""
    row = {f"teacher_mean_{i}": float(m) for i, m in enumerate(distribution.mean)}
    row.update({f"teacher_std_{i}": float(s) for i, s in enumerate(distribution.std)})
    row["kl_to_target"] = distribution.kl(target)
    return row
