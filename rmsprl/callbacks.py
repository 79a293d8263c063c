"""The curriculum loop inside SB3's ``learn``: callbacks, and what is done with each row.

:class:`IterationCallback` ends an iteration (:class:`rmsprl.curriculum.CurriculumIteration`)
every ``n_step`` env steps, exactly, and hands its row to each row writer in turn: the
metrics file (:class:`rmsprl.run_files.MetricsWriter`), SB3's logger (:class:`LoggerScalars`,
TensorBoard), the log line (:class:`IterationLog`) and :class:`CheckpointAtRolloutStart`, which
saves the run at the start of SB3's next rollout, the first point after a boundary where SB3's
state is whole (the pending transitions stored and trained on, at most ``train_freq - 1`` steps
later). :class:`ProgressBarCallback` moves a progress bar.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from tqdm import tqdm

from rmsprl.curriculum import CurriculumIteration

log = logging.getLogger(__name__)

RowWriter = Callable[[dict[str, Any]], None]


class IterationCallback(BaseCallback):
    """Ends an iteration every ``n_step`` env steps (one modulo per env step) and gives its row
    to each of ``writers``, in order."""

    def __init__(
        self, curriculum: CurriculumIteration, n_step: int, writers: Sequence[RowWriter]
    ) -> None:
        super().__init__()
        self.curriculum = curriculum
        self.n_step = n_step
        self.writers = list(writers)

    def _on_step(self) -> bool:
        if self.num_timesteps % self.n_step == 0:
            row = self.curriculum.end(self.num_timesteps, self.model)
            for write in self.writers:
                write(row)
        return True


class CheckpointAtRolloutStart(BaseCallback):
    """Calls ``save`` at the first rollout start after an iteration's row, but the last's (the
    final files replace the checkpoints then)."""

    def __init__(self, save: Callable[[], object], iterations: int) -> None:
        super().__init__()
        self.save = save
        self.iterations = iterations
        self.due = False

    def write(self, row: dict[str, Any]) -> None:
        self.due = row["iteration"] < self.iterations

    def _on_rollout_start(self) -> None:
        if self.due:
            self.due = False
            self.save()

    def _on_step(self) -> bool:
        return True


class ProgressBarCallback(BaseCallback):
    """Moves ``bar`` (a tqdm bar counting env steps) in steps of ``every`` env steps."""

    def __init__(self, bar: tqdm, every: int = 256) -> None:
        super().__init__()
        self.bar = bar
        self.every = every
        # Counted here: a disabled bar (progress_bar=false) keeps its own count at 0.
        self._shown = bar.n

    def _on_step(self) -> bool:
        if self.num_timesteps - self._shown >= self.every:
            self.bar.update(self.num_timesteps - self._shown)
            self._shown = self.num_timesteps
        return True


class LoggerScalars:
    """Each row's finite numbers as ``curriculum/<column>`` scalars of SB3's logger, dumped at
    the row's env step (TensorBoard's x axis)."""

    def __init__(self, logger: Logger) -> None:
        self.logger = logger

    def write(self, row: dict[str, Any]) -> None:
        for key, value in row.items():
            if key != "iteration" and isinstance(value, int | float) and math.isfinite(value):
                self.logger.record(f"curriculum/{key}", value)
        self.logger.dump(step=row["env_steps"])


class IterationLog:
    """One log line per iteration: the distribution, the training and the evaluation numbers."""

    def __init__(self, context_dim: int, iterations: int) -> None:
        self.context_dim = context_dim
        self.iterations = iterations

    def write(self, row: dict[str, Any]) -> None:
        log.info(self.line(row))

    def line(self, row: dict[str, Any]) -> str:
        mean = ", ".join(f"{row[f'teacher_mean_{i}']:.2f}" for i in range(self.context_dim))
        std = ", ".join(f"{row[f'teacher_std_{i}']:.2f}" for i in range(self.context_dim))
        parts = [
            f"iter {row['iteration']:>4}/{self.iterations}",
            f"steps {row['env_steps']}",
            f"mean ({mean}) std ({std})",
        ]
        if "kl_to_target" in row:  # teachers without a target distribution have no KL
            parts.append(f"KL→target {row['kl_to_target']:.3g}")
        parts.append(f"train return {row['train_return']:.3g} ({row['n_episodes']} ep)")
        if "alpha" in row:
            parts.append(
                f"α {row['alpha']:.3g}" + ("" if row.get("update_ok") else " (update failed)")
            )
        if "eval_success" in row:
            parts.append(f"eval success {row['eval_success']:.2f} return {row['eval_return']:.3g}")
        return " | ".join(parts)
