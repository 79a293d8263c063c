"""ALP-GMM (Portelas et al., CoRL 2019): sample where the absolute learning progress is.

Each finished episode's context ``c`` and discounted return ``R`` are compared with the
nearest earlier context in a history of the last ``buffer_size`` episodes (s_BUFFER): its
absolute learning progress is ``ALP = |R − R_nearest|``. Every ``n_rollout`` episodes
(n_ROLLOUT) Gaussian mixtures with ``components_min`` … ``components_max`` components are fit
on the last ``n_rollout`` points ``(c, ALP)`` and the one with the best information criterion
is kept. A new context comes from one of its Gaussians, picked with probability proportional
to the Gaussian's mean ALP (a bandit whose arms are the Gaussians), or, with probability
``p_rand`` (p_RAND) and throughout the first ``n_rollout`` episodes, uniformly from the context
space. As in the teachDeepRL code, with the nearest neighbour found exactly.
"""

from __future__ import annotations

import logging
import warnings
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from sklearn.exceptions import ConvergenceWarning
from sklearn.mixture import GaussianMixture
from threadpoolctl import threadpool_limits

from rmsprl.distributions import GaussianContextDistribution
from rmsprl.errors import require
from rmsprl.teachers.base import Teacher
from rmsprl.teachers.episodes import Episode
from rmsprl.teachers.goal_gan import recent_context_metrics

log = logging.getLogger(__name__)

CRITERIA = {"aic": GaussianMixture.aic, "bic": GaussianMixture.bic}


class ALPGMMTeacher(Teacher):
    """Samples contexts from a GMM over (context, absolute learning progress)."""

    extra_metrics = (
        "alp_gmm_fits",
        "alp_gmm_components",
        "alp_gmm_mean_alp",
        "alp_gmm_max_arm_alp",
    )

    def __init__(
        self,
        p_rand: float,
        n_rollout: int,
        buffer_size: int,
        components_min: int,
        components_max: int,
        criterion: str,
        em_inits: int,
        **runtime: Any,
    ) -> None:
        super().__init__(**runtime)
        require(0.0 <= p_rand <= 1.0, "p_rand", f"must be in [0, 1], got {p_rand}")
        for name, value in (
            ("n_rollout", n_rollout),
            ("buffer_size", buffer_size),
            ("components_min", components_min),
            ("em_inits", em_inits),
        ):
            require(_is_count(value), name, f"must be an integer >= 1, got {value!r}")
        require(
            _is_count(components_max) and components_max >= components_min,
            "components_max",
            f"must be an integer >= components_min ({components_min}), got {components_max!r}",
        )
        require(
            components_min <= n_rollout,
            "components_min",
            f"must be <= n_rollout ({n_rollout}): a mixture needs a point per component, "
            f"got {components_min}",
        )
        require(
            criterion in CRITERIA,
            "criterion",
            f"must be one of {sorted(CRITERIA)}, got {criterion!r}",
        )
        self.p_rand = float(p_rand)
        self.n_rollout = int(n_rollout)
        self.buffer_size = int(buffer_size)
        self.components = range(int(components_min), int(components_max) + 1)
        self.criterion = criterion
        self.em_inits = int(em_inits)

        # History for the nearest-neighbour ALP (s_BUFFER) and the points of the next fit.
        self._history_contexts: deque[np.ndarray] = deque(maxlen=self.buffer_size)
        self._history_returns: deque[float] = deque(maxlen=self.buffer_size)
        self._fit_points: deque[np.ndarray] = deque(maxlen=self.n_rollout)
        self._recent: deque[np.ndarray] = deque(maxlen=self.n_rollout)
        # The kept mixture over (context, ALP): component means, covariances, weights.
        self.means: np.ndarray | None = None
        self.covariances: np.ndarray | None = None
        self.weights: np.ndarray | None = None
        self.n_episodes = 0
        self.n_fits = 0

    # -- sampling ---------------------------------------------------------------------------

    def sample(self) -> np.ndarray:
        if self.means is None or self.rng.random() < self.p_rand:
            context = self.rng.uniform(self.low, self.high)
        else:
            index = int(self.rng.choice(len(self.means), p=self.arm_probabilities()))
            # The component's marginal over the context coordinates (its ALP one dropped).
            component = GaussianContextDistribution.from_covariance(
                self.means[index, :-1], self.covariances[index, :-1, :-1]
            )
            context = component.sample(self.rng, 1, self.low, self.high)[0]
        self._recent.append(context)
        return context.copy()

    def arm_probabilities(self) -> np.ndarray:
        """Each Gaussian's chance to be picked: its mean ALP over their sum (uniform if all 0)."""
        alp = np.maximum(self.means[:, -1], 0.0)
        if alp.sum() <= 0.0:
            return np.full(len(alp), 1.0 / len(alp))
        return alp / alp.sum()

    # -- learning ---------------------------------------------------------------------------

    def on_episode_end(self, episode: Episode) -> None:
        context = np.asarray(episode.context, dtype=np.float64)
        alp = self.learning_progress(context, float(episode.discounted_return))
        self._history_contexts.append(context)
        self._history_returns.append(float(episode.discounted_return))
        self._fit_points.append(np.append(context, alp))
        self.n_episodes += 1
        if self.n_episodes % self.n_rollout == 0:
            self.fit()

    def learning_progress(self, context: np.ndarray, episode_return: float) -> float:
        """``|R − R_nearest|`` against the nearest context in the history (0 if it is empty)."""
        if not self._history_contexts:
            return 0.0
        distances = np.linalg.norm(np.asarray(self._history_contexts) - context, axis=1)
        return abs(episode_return - self._history_returns[int(np.argmin(distances))])

    def fit(self) -> None:
        """Fit one mixture per number of components on the last points; keep the best one."""
        points = np.asarray(self._fit_points)
        seed = int(self.rng.integers(2**31 - 1))
        best, best_score = None, np.inf
        # One BLAS thread: the matrices are D+1 square, and on a busy machine OpenBLAS's
        # threads turn each 3x3 solve into milliseconds of waiting.
        with warnings.catch_warnings(), np.errstate(under="ignore"), threadpool_limits(1, "blas"):
            warnings.simplefilter("ignore", ConvergenceWarning)
            for k in self.components:
                if k > len(points):
                    break
                gmm = GaussianMixture(
                    k, covariance_type="full", n_init=self.em_inits, random_state=seed
                ).fit(points)
                score = CRITERIA[self.criterion](gmm, points)
                if score < best_score:
                    best, best_score = gmm, score
        if best is None:
            return
        self.means = best.means_.copy()
        self.covariances = best.covariances_.copy()
        self.weights = best.weights_.copy()
        self.n_fits += 1
        log.debug("ALP-GMM: fit %d, %d components", self.n_fits, len(self.means))

    # -- reporting --------------------------------------------------------------------------

    def update(self, episodes: Sequence[Episode]) -> dict[str, float]:
        # ALP-GMM adapts in on_episode_end, every n_rollout episodes; here it only reports.
        points = np.asarray(self._fit_points)
        fitted = self.means is not None
        return {
            "alp_gmm_fits": self.n_fits,
            "alp_gmm_components": len(self.means) if fitted else 0,
            "alp_gmm_mean_alp": float(points[:, -1].mean()) if len(points) else float("nan"),
            "alp_gmm_max_arm_alp": float(self.means[:, -1].max()) if fitted else float("nan"),
        }

    def metrics(self) -> dict[str, float]:
        """Mean and std of the last ``n_rollout`` contexts handed out (no target: no KL)."""
        return recent_context_metrics(self._recent, self.context_dim)

    # -- state ------------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        def listed(array: np.ndarray | None) -> list | None:
            return None if array is None else array.tolist()

        return {
            **super().state_dict(),
            "history_contexts": [c.tolist() for c in self._history_contexts],
            "history_returns": list(self._history_returns),
            "fit_points": [p.tolist() for p in self._fit_points],
            "recent": [c.tolist() for c in self._recent],
            "means": listed(self.means),
            "covariances": listed(self.covariances),
            "weights": listed(self.weights),
            "n_episodes": self.n_episodes,
            "n_fits": self.n_fits,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        def array(values: Any) -> np.ndarray | None:
            return None if values is None else np.asarray(values, dtype=np.float64)

        super().load_state_dict(state)
        self._history_contexts = deque(
            (array(c) for c in state["history_contexts"]), maxlen=self.buffer_size
        )
        self._history_returns = deque(
            (float(r) for r in state["history_returns"]), maxlen=self.buffer_size
        )
        self._fit_points = deque((array(p) for p in state["fit_points"]), maxlen=self.n_rollout)
        self._recent = deque((array(c) for c in state["recent"]), maxlen=self.n_rollout)
        self.means = array(state["means"])
        self.covariances = array(state["covariances"])
        self.weights = array(state["weights"])
        self.n_episodes = int(state["n_episodes"])
        self.n_fits = int(state["n_fits"])


def _is_count(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= 1
