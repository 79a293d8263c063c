"""What a teacher learns from: finished episodes, and the wrapper that records them.

:class:`CurriculumWrapper` sits between SB3 and an env: at every reset (SB3's automatic ones
included, which pass no options) it asks the teacher for a context and hands it to the env the
Gymnasium way, ``reset(options={"context": c})``; while the episode runs it accumulates the
discounted return and, per RM transition ``(q, q')``, the discounted reward, with ``t``
counted from 0 at the episode's first step (SPEC §2; the published code was off by one power
of γ here).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from rmsprl.reward_machines import RewardMachine


@dataclass(frozen=True)
class Episode:
    """One finished episode, as the teacher sees it."""

    context: np.ndarray
    discounted_return: float
    transition_returns: (
        np.ndarray
    )  # Σ_t γ^t r_{t+1} per RM transition, in machine.rm_transitions order
    length: int
    success: bool


def episode_state(episode: Episode) -> dict[str, Any]:
    """An episode as JSON-serialisable values (for a teacher's ``state_dict``)."""
    return {
        "context": episode.context.tolist(),
        "discounted_return": episode.discounted_return,
        "transition_returns": episode.transition_returns.tolist(),
        "length": episode.length,
        "success": episode.success,
    }


def episode_from_state(state: dict[str, Any]) -> Episode:
    """Inverse of :func:`episode_state`."""
    return Episode(
        context=np.asarray(state["context"], dtype=np.float64),
        discounted_return=float(state["discounted_return"]),
        transition_returns=np.asarray(state["transition_returns"], dtype=np.float64),
        length=int(state["length"]),
        success=bool(state["success"]),
    )


@dataclass(frozen=True)
class EpisodeBatch:
    """The episodes of one iteration stacked into arrays, for vectorised teacher objectives."""

    contexts: np.ndarray  # (N, D)
    returns: np.ndarray  # (N,)
    transition_returns: np.ndarray  # (N, n_rm_transitions)
    lengths: np.ndarray  # (N,)
    successes: np.ndarray  # (N,) bool

    @classmethod
    def from_episodes(
        cls, episodes: Sequence[Episode], context_dim: int, n_transitions: int
    ) -> EpisodeBatch:
        if not episodes:
            return cls(
                np.zeros((0, context_dim)),
                np.zeros(0),
                np.zeros((0, n_transitions)),
                np.zeros(0, dtype=np.int64),
                np.zeros(0, dtype=bool),
            )
        return cls(
            np.stack([e.context for e in episodes]).astype(np.float64),
            np.array([e.discounted_return for e in episodes], dtype=np.float64),
            np.stack([e.transition_returns for e in episodes]).astype(np.float64),
            np.array([e.length for e in episodes], dtype=np.int64),
            np.array([e.success for e in episodes], dtype=bool),
        )

    def __len__(self) -> int:
        return len(self.returns)


class CurriculumWrapper(gym.Wrapper):
    """Draws each episode's context from ``sample_context`` and records finished episodes."""

    def __init__(
        self,
        env: gym.Env,
        sample_context: Callable[[], np.ndarray],
        machine: RewardMachine,
        gamma: float,
        on_episode_end: Callable[[Episode], None] | None = None,
    ) -> None:
        super().__init__(env)
        self._sample_context = sample_context
        self._on_episode_end = on_episode_end
        self._gamma = gamma
        self._index = machine.transition_index
        self._n_transitions = len(machine.rm_transitions)
        self.finished: list[Episode] = []
        self._start_episode(None)

    def bind(
        self,
        sample_context: Callable[[], np.ndarray],
        on_episode_end: Callable[[Episode], None] | None = None,
    ) -> None:
        """Attach the teacher's callables (after unpickling, which drops them)."""
        self._sample_context = sample_context
        self._on_episode_end = on_episode_end

    def __getstate__(self) -> dict[str, Any]:
        # The teacher is checkpointed on its own; pickling its bound methods here would
        # store a second, detached copy of it.
        state = self.__dict__.copy()
        state["_sample_context"] = None
        state["_on_episode_end"] = None
        return state

    def _start_episode(self, context: np.ndarray | None) -> None:
        self._context = context
        self._discount = 1.0
        self._return = 0.0
        self._transition_returns = np.zeros(self._n_transitions)
        self._length = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        options = dict(options or {})
        if "context" not in options:
            options["context"] = self._sample_context()
        self._start_episode(np.asarray(options["context"], dtype=np.float64))
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        ended = terminated or truncated
        self.record(reward, info["rm_transition"], ended, bool(info["success"]))
        return obs, reward, terminated, truncated, info

    def record(
        self, reward: float, rm_transition: tuple[int, int], ended: bool, success: bool
    ) -> None:
        """Account for a step the env took (its reward and RM transition); an episode that
        ``ended`` goes to ``finished`` and to the teacher. :meth:`step` calls it; a seed group
        that steps the envs as arrays (:mod:`rmsprl.envs.batch`) calls it for each env."""
        discounted = self._discount * reward
        self._return += discounted
        self._transition_returns[self._index[rm_transition]] += discounted
        self._discount *= self._gamma
        self._length += 1
        if ended:
            episode = Episode(
                context=self._context,
                discounted_return=self._return,
                transition_returns=self._transition_returns,
                length=self._length,
                success=success,
            )
            self.finished.append(episode)
            if self._on_episode_end is not None:
                self._on_episode_end(episode)

    def next_context(self) -> np.ndarray:
        """Start the next episode's accounting under the teacher's next context, and return it
        (what :meth:`reset` hands the env, for a caller that resets the env itself)."""
        context = np.asarray(self._sample_context(), dtype=np.float64)
        self._start_episode(context)
        return context

    def pop_finished(self) -> list[Episode]:
        """The episodes finished since the last call (the teacher's data for one iteration)."""
        finished, self.finished = self.finished, []
        return finished
