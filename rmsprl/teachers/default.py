"""Default and Default*: no curriculum, every context drawn from the target distribution."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from rmsprl.distributions import GaussianContextDistribution
from rmsprl.teachers.base import Teacher, distribution_metrics
from rmsprl.teachers.episodes import Episode


class DefaultTeacher(Teacher):
    """Samples the target distribution φ (truncated to the context bounds) and never adapts."""

    def __init__(self, target: GaussianContextDistribution, **runtime: Any) -> None:
        super().__init__(**runtime)
        self._check_in_bounds("target", target)
        self.target = target

    def sample(self) -> np.ndarray:
        return self.target.sample(self.rng, 1, self.low, self.high)[0]

    def update(self, episodes: Sequence[Episode]) -> dict[str, float]:
        return {}

    def metrics(self) -> dict[str, float]:
        return distribution_metrics(self.target, self.target)
