"""A seed group's training envs, one per seed, stepped in lockstep with their episodes reset.

Each seed's env is its :class:`~rmsprl.teachers.episodes.CurriculumWrapper` around the env chain
``gymnasium.make`` built, with its own teacher. :class:`LockstepEnvs` steps them all: where
the chains have a vectorised batch (:func:`rmsprl.envs.batch.vectorised_batch`, the two-door
grid's) the batch takes the step and each wrapper accounts for it
(:meth:`~rmsprl.teachers.episodes.CurriculumWrapper.record`, then
:meth:`~rmsprl.teachers.episodes.CurriculumWrapper.next_context` for an episode that
ended); otherwise each wrapper steps its env. Either way a seed's transitions, episodes and
teacher calls are those of its wrapper stepped alone (``tests/test_seed_group.py`` compares
whole runs).

The Python env chains are what checkpoints pickle: :meth:`LockstepEnvs.sync` writes the
batch's state into them, and a batch reads it back from them when it is made.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rmsprl.envs.batch import env_chain, vectorised_batch
from rmsprl.teachers.episodes import CurriculumWrapper


class LockstepEnvs:
    """``wrappers`` (one per seed), each at its current observation ``obs`` (``[n, *obs]``)."""

    def __init__(self, wrappers: Sequence[CurriculumWrapper], obs: np.ndarray) -> None:
        self.wrappers = list(wrappers)
        self.obs = np.array(obs)
        self._batch = vectorised_batch([w.env for w in self.wrappers])
        self._chains = [env_chain(w.env) for w in self.wrappers]
        if self._batch is not None:
            self._batch.read_chains(self._chains)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, ...]:
        """Every env takes its action; ``(next_obs, rewards, terminated, truncated)`` as each
        ``env.step`` returned them (an ended episode's final observation). The envs whose
        episode ended are reset to their teacher's next context: :attr:`obs` is then the
        observation each seed acts on next."""
        if self._batch is None:
            return self._step_each(actions)
        n = len(self.wrappers)
        step = self._batch.step(actions, np.ones(n, dtype=bool))
        ended = step.terminated | step.truncated
        # As Python scalars, once: indexing the arrays entry by entry costs more than the
        # accounting itself.
        records = zip(step.rewards.tolist(), map(tuple, step.rm_transitions.tolist()),
                      ended.tolist(), step.success.tolist(), strict=True)  # fmt: skip
        for wrapper, (reward, transition, done, success) in zip(
            self.wrappers, records, strict=True
        ):
            wrapper.record(reward, transition, done, success)
        self.obs = step.obs.copy()
        if ended.any():
            indices = np.flatnonzero(ended)
            contexts = [self.wrappers[k].next_context() for k in indices]
            self.obs[indices] = self._batch.reset_envs(indices, np.stack(contexts))
        return step.obs, step.rewards, step.terminated, step.truncated

    def _step_each(self, actions: np.ndarray) -> tuple[np.ndarray, ...]:
        n = len(self.wrappers)
        next_obs = np.empty_like(self.obs)
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        for k, wrapper in enumerate(self.wrappers):
            o, rewards[k], terminated[k], truncated[k], _ = wrapper.step(actions[k])
            next_obs[k] = o
            if terminated[k] or truncated[k]:
                o, _ = wrapper.reset()
            self.obs[k] = o
        return next_obs, rewards, terminated, truncated

    def sync(self) -> None:
        """Bring every Python env chain up to the batch's state (before it is pickled)."""
        if self._batch is not None:
            self._batch.write_chains(self._chains)
