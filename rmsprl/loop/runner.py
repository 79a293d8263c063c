"""The curriculum loop of SPEC §2 (Algorithm 1 of the supplement), put together.

One SB3 ``learn`` call drives the whole run. Its callbacks (:mod:`rmsprl.loop.callbacks`) end an
iteration every ``n_step`` env steps, exactly (:class:`rmsprl.loop.curriculum.CurriculumIteration`:
the teacher's update, the evaluation), write its row to ``metrics.csv``, TensorBoard and the
log, and checkpoint the run at the next point where SB3's state is whole. This module builds
those pieces, resumes from the last complete checkpoint (producing exactly the rows, and values,
an uninterrupted run does), writes the final files and turns a failed write into one line that
says what survives.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.logger import configure
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from rmsprl.errors import require
from rmsprl.loop.callbacks import (
    CheckpointAtRolloutStart,
    IterationCallback,
    IterationLog,
    LoggerScalars,
    ProgressBarCallback,
    RowWriter,
    run_summary,
    write_hparams,
)
from rmsprl.loop.curriculum import CurriculumIteration, resumed_progress
from rmsprl.loop.driver import SeedRun
from rmsprl.loop.life import RunLife, check_schedule
from rmsprl.rundir import layout
from rmsprl.rundir.checkpoint import Checkpoint
from rmsprl.rundir.layout import MetricsWriter, metric_columns
from rmsprl.rundir.planning import StartPlan
from rmsprl.rundir.replay_buffer import load_replay_buffer, save_replay_buffer
from rmsprl.teachers.episodes import CurriculumWrapper

log = logging.getLogger(__name__)


class _LearnerFiles:
    """An SB3 learner's two checkpoint files, for
    :func:`rmsprl.rundir.checkpoint.write_checkpoint`: the model without its replay buffer, and
    the buffer's filled rows (:mod:`rmsprl.rundir.replay_buffer`)."""

    def __init__(self, learner: BaseAlgorithm) -> None:
        self.learner = learner

    def save(self, path: Path) -> None:
        self.learner.save(path, exclude=["replay_buffer"])

    def save_replay_buffer(self, path: Path) -> None:
        save_replay_buffer(self.learner.replay_buffer, path)


class CurriculumRunner:
    """Trains ``learner`` (SB3's ``learn``) on the contexts the run's teacher picks:
    ``iterations`` × ``n_step`` steps. A :class:`~rmsprl.loop.driver.Runner` of one seed."""

    groups_seeds: ClassVar[bool] = False

    @staticmethod
    def learner_for(runs: Sequence[SeedRun], make_learner: Callable[..., Any]) -> BaseAlgorithm:
        """The seed's SB3 learner: ``make_learner(env=, seed=)``."""
        (run,) = runs
        return make_learner(env=run.train_env, seed=run.seed)

    def __init__(
        self,
        runs: Sequence[SeedRun],
        make_learner: Callable[..., Any],
        *,
        learner: BaseAlgorithm,
        n_step: int,
        iterations: int,
        eval_every: int,
        keep_checkpoints: int = 2,
        progress_bar: bool = True,
    ) -> None:
        check_schedule(n_step, iterations, eval_every, keep_checkpoints)
        require(len(runs) == 1, "runs", f"holds {len(runs)} seeds; this runner trains one")
        (run,) = runs
        self.learner = learner
        self.teacher = run.teacher
        self.train_env = run.train_env
        self.evaluator = run.evaluator
        self.output_dir = run.output_dir
        self.run_config = run.run_config
        self.labels = dict(run.labels)  # method, case, budget, protocol: the run's choices
        self.writers = run.writers  # the run's own row writers, before those run() is given
        self.n_step = n_step
        self.iterations = iterations
        self.eval_every = eval_every
        self.keep_checkpoints = keep_checkpoints
        self.progress_bar = progress_bar
        self.columns = [*metric_columns(run.teacher.context_dim), *run.teacher.extra_metric_names()]
        self.curriculum = self._curriculum(run.train_env)
        self.life = RunLife(
            self.output_dir,
            self.run_config,
            iterations,
            keep_checkpoints,
            lambda: f"at iteration {self.curriculum.iteration}",
        )

    @property
    def metrics_path(self) -> Path:
        return self.output_dir / layout.METRICS_FILE

    @property
    def policy_path(self) -> Path:
        return self.output_dir / layout.POLICY_FILE

    @property
    def teacher_path(self) -> Path:
        return self.output_dir / layout.TEACHER_FILE

    def plan(self) -> StartPlan:
        """What running in this directory will do (start, resume, nothing), deciding by reading
        only; raises a one-line ConfigError (CheckpointError) when the start must be refused."""
        return self.life.plan()

    def run(
        self, plan: StartPlan | None = None, writers: Sequence[RowWriter] = ()
    ) -> list[dict[str, Any]]:
        """Run (or resume, or recognise as finished) every iteration; return the metrics rows.

        ``plan`` is :meth:`plan`'s answer, when the caller has asked already. ``writers`` are
        called with each iteration's row after the run's own (metrics file, TensorBoard, log),
        before the iteration's checkpoint.
        """
        self.output_dir.mkdir(parents=True, exist_ok=True)
        plan = self.plan() if plan is None else plan
        if (finished := self.life.prepare(plan)) is not None:
            return finished
        if plan.checkpoint is not None:
            self.restore(plan.checkpoint)
            log.info(
                "resuming from %s (iteration %d of %d)",
                plan.checkpoint.path,
                self.curriculum.iteration,
                self.iterations,
            )
        logger = configure(str(self.output_dir / layout.TENSORBOARD_DIR), ["tensorboard"])
        self.learner.set_logger(logger)
        self.curriculum.start_clock()
        checkpoints = CheckpointAtRolloutStart(self.checkpoint, self.iterations)
        with (
            self.life.write_errors(),
            contextlib.closing(self.life.metrics(self.columns, self.curriculum.rows)) as metrics,
            logging_redirect_tqdm(),
            tqdm(
                total=self.iterations * self.n_step,
                initial=self.learner.num_timesteps,
                unit="step",
                disable=None if self.progress_bar else True,
                dynamic_ncols=True,
            ) as bar,
        ):
            row_writers = [
                metrics.write,
                LoggerScalars(logger).write,
                IterationLog(self.teacher.context_dim, self.iterations).write,
                checkpoints.write,
                *self.writers,
                *writers,
            ]
            callback = CallbackList(
                [
                    ProgressBarCallback(bar),
                    IterationCallback(self.curriculum, self.n_step, row_writers),
                    checkpoints,
                ]
            )
            self.learner.learn(
                self.iterations * self.n_step - self.learner.num_timesteps,
                callback=callback,
                log_interval=None,
                reset_num_timesteps=self.learner.num_timesteps == 0,
            )
            self._write_final_results(metrics)
            write_hparams(logger, self.run_config, self.curriculum.rows, self.labels)
        self.evaluator.close()
        log.info("%s", run_summary(self.curriculum.rows, self.output_dir, self.teacher.context_dim))
        return self.curriculum.rows

    def _write_final_results(self, metrics: MetricsWriter) -> None:
        """The run directory's final files, checkpoint and marker (:meth:`RunLife.finish`)."""
        self.life.finish(
            metrics,
            self.curriculum.rows,
            lambda path: self.learner.save(path, exclude=["replay_buffer"]),
            self.teacher.state_dict(),
            lambda: self.checkpoint(keep=1),
        )

    def checkpoint(self, keep: int | None = None) -> Path:
        """Write a checkpoint of the whole run as it stands (called between SB3 rollouts, and
        once SB3's ``learn`` has returned), keeping the newest ``keep`` (default
        ``keep_checkpoints``)."""
        state = {
            "env": self.learner.get_env(),
            "teacher": self.teacher.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": np.random.get_state(),  # noqa: NPY002  (SB3's replay sampling uses it)
            "rows": self.curriculum.rows,
            "wall_s": self.curriculum.wall_s,
        }
        files = _LearnerFiles(self.learner)
        return self.life.checkpoint(self.curriculum.iteration, files, state, keep)

    def restore(self, checkpoint: Checkpoint) -> None:
        """Continue from ``checkpoint``: learner, replay buffer, env, teacher and generators."""
        state = checkpoint.state
        vec_env = state["env"]
        train_env = vec_env.envs[0]
        while not isinstance(train_env, CurriculumWrapper):
            train_env = train_env.env
        train_env.bind(self.teacher.sample, self.teacher.on_episode_end)
        learner = type(self.learner).load(
            checkpoint.learner_path, env=vec_env, device=self.learner.device, force_reset=False
        )
        learner.replay_buffer = load_replay_buffer(checkpoint.replay_buffer_path, learner.device)
        self.teacher.load_state_dict(state["teacher"])
        torch.set_rng_state(state["torch_rng"])
        np.random.set_state(state["numpy_rng"])  # noqa: NPY002
        self.learner, self.train_env = learner, train_env
        self.curriculum = self._curriculum(train_env, resumed_progress(checkpoint.iteration, state))

    def _curriculum(
        self, train_env: CurriculumWrapper, progress: dict[str, Any] | None = None
    ) -> CurriculumIteration:
        return CurriculumIteration(
            self.teacher,
            train_env,
            self.evaluator,
            iterations=self.iterations,
            eval_every=self.eval_every,
            **(progress or {}),
        )
