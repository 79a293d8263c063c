"""One iteration of Algorithm 1 (SPEC §2), the part of the curriculum loop that is the method.

Every ``n_step`` env steps an iteration ends: the episodes that finished in it go to the
teacher, which updates its context distribution; every ``eval_every`` iterations (and at the
last) the policy is evaluated on the target's fixed contexts; the iteration's numbers are one
row of ``metrics.csv``. What drives the steps (SB3's ``learn``, :mod:`rmsprl.loop.callbacks`) and
what is done with a row (written, logged, checkpointed) are not here, so that a runner of
another shape (many seeds in one process) reuses this piece as it is.
"""

from __future__ import annotations

import time
from dataclasses import KW_ONLY, dataclass, field
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

from rmsprl.loop.evaluation import Evaluator
from rmsprl.teachers import Teacher
from rmsprl.teachers.episodes import CurriculumWrapper


@dataclass(eq=False)
class CurriculumIteration:
    """Ends iterations of a run of ``iterations``: ``end`` returns each one's metrics row.

    ``iteration`` and ``rows`` are those already done (a resumed run's); ``wall_offset`` is
    the wall time they took, so that ``wall_s`` counts the run's whole time.
    """

    teacher: Teacher
    train_env: CurriculumWrapper
    evaluator: Evaluator
    _: KW_ONLY
    iterations: int
    eval_every: int
    iteration: int = 0
    rows: list[dict[str, Any]] = field(default_factory=list)
    wall_offset: float = 0.0

    def __post_init__(self) -> None:
        self.rows = list(self.rows)  # any iterable of rows, held as this run's own list
        self._started = time.perf_counter()

    def start_clock(self) -> None:
        """Count ``wall_s`` from now (on top of ``wall_offset``)."""
        self._started = time.perf_counter()

    @property
    def wall_s(self) -> float:
        return self.wall_offset + time.perf_counter() - self._started

    @property
    def evaluation_due(self) -> bool:
        """Whether the iteration just ended (``iteration``) is evaluated."""
        return self.iteration % self.eval_every == 0 or self.iteration == self.iterations

    @property
    def evaluation_due_next(self) -> bool:
        """Whether the iteration now running is evaluated when it ends."""
        following = self.iteration + 1
        return following % self.eval_every == 0 or following == self.iterations

    def end(
        self,
        env_steps: int,
        policy: BaseAlgorithm | None = None,
        evaluation: dict[str, float] | None = None,
    ) -> dict[str, Any]:
        """End the current iteration at ``env_steps`` total env steps; return its row.

        When it is evaluated, ``policy`` is evaluated here, unless the caller ran the
        evaluation itself and passes its result, ``evaluation`` (with its ``eval_s``): a seed
        group evaluates all its seeds in one batched pass (:mod:`rmsprl.loop.seed_group`).
        """
        self.iteration += 1
        # ALGO LOGIC: the episodes that finished during the iteration go to the teacher.
        episodes = self.train_env.pop_finished()
        row: dict[str, Any] = {
            "iteration": self.iteration,
            "env_steps": env_steps,
            "n_episodes": len(episodes),
            "train_return": _mean([e.discounted_return for e in episodes]),
            "train_success": _mean([float(e.success) for e in episodes]),
        }
        start = time.perf_counter()
        # ALGO LOGIC: the teacher's update of the context distribution (SPEC §3–§4).
        row.update(self.teacher.update(episodes))
        row["teacher_update_s"] = time.perf_counter() - start
        row.update(self.teacher.metrics())
        if self.evaluation_due and evaluation is not None:
            row.update(evaluation)
        elif self.evaluation_due:
            start = time.perf_counter()
            # ALGO LOGIC: the policy on the target's fixed contexts (SPEC §5).
            row.update(self.evaluator.evaluate(policy))
            row["eval_s"] = time.perf_counter() - start
        row["wall_s"] = self.wall_s
        self.rows.append(row)
        return row


def resumed_progress(iteration: int, state: dict[str, Any]) -> dict[str, Any]:
    """:class:`CurriculumIteration`'s ``iteration``, ``rows`` and ``wall_offset`` for a run
    resumed at ``iteration`` from a checkpoint's ``state`` (its ``rows`` and ``wall_s``)."""
    return {"iteration": iteration, "rows": state["rows"], "wall_offset": float(state["wall_s"])}


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")
