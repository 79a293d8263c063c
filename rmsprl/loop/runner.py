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
import json
import logging
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.common.logger import configure
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from rmsprl import limits
from rmsprl.errors import ConfigError, RunError, require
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
from rmsprl.loop.episodes import CurriculumWrapper
from rmsprl.rundir import atomic, layout
from rmsprl.rundir.checkpoint import Checkpoint, latest_checkpoint, write_checkpoint
from rmsprl.rundir.layout import MetricsWriter, metric_columns
from rmsprl.rundir.planning import FINISHED, StartPlan, plan_start, prepare

log = logging.getLogger(__name__)


def check_schedule(n_step: int, iterations: int, eval_every: int, keep_checkpoints: int) -> None:
    """The loop's settings, each an integer in its range; raises ConfigError naming the field."""
    for name, value in (
        ("n_step", n_step),
        ("iterations", iterations),
        ("eval_every", eval_every),
        ("keep_checkpoints", keep_checkpoints),
    ):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ConfigError(name, f"must be an integer >= 1, got {value!r}")
    for name, value, limit in (
        ("n_step", n_step, limits.MAX_N_STEP),
        ("iterations", iterations, limits.MAX_ITERATIONS),
        ("keep_checkpoints", keep_checkpoints, limits.MAX_KEEP_CHECKPOINTS),
    ):
        if value > limit:
            raise ConfigError(name, f"must be an integer <= {limit}, got {value!r}")
    if n_step * iterations > limits.MAX_ENV_STEPS:
        raise ConfigError(
            "n_step",
            f"n_step x iterations must be <= {limits.MAX_ENV_STEPS} env steps, got "
            f"{n_step} x {iterations} = {n_step * iterations}",
        )


@contextlib.contextmanager
def write_errors(
    run_dir: Path, when: Callable[[], str], path: Path | None = None
) -> Iterator[None]:
    """Turn a failed write (full disk, read-only directory) into one clear RunError: an
    :class:`atomic.WriteError` names its file; any other OS error is one of ``path``'s. The
    message says ``when()`` (``at iteration 7``) and what survives in ``run_dir``."""
    try:
        yield
    except OSError as err:
        if not isinstance(err, atomic.WriteError) and path is None:
            raise
        where = err.path if isinstance(err, atomic.WriteError) else path
        last = latest_checkpoint(run_dir)
        kept = (
            f"the last complete checkpoint, {last.name}, is intact" if last else "no checkpoint yet"
        )
        raise RunError(
            f"cannot write {where} ({err.strerror or err}) {when()}; {kept}: make room or fix "
            "permissions, then rerun the same command to resume"
        ) from None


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
        return plan_start(self.output_dir, self.run_config, self.iterations)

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
        with self._write_errors(self.output_dir):
            prepare(self.output_dir, plan, self.run_config, self.iterations)
        if plan.kind == FINISHED:
            log.info("%s already holds this finished run; nothing to do", self.output_dir)
            return layout.read_rows(self.metrics_path)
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
            self._write_errors(),
            contextlib.closing(
                MetricsWriter(self.metrics_path, self.columns, self.curriculum.rows)
            ) as metrics,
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
        """The final files, each atomically, and the final checkpoint (the only one that stays:
        a larger ``runner.iterations`` continues from it), then the marker that makes the run
        finished. A kill or a full disk before the marker leaves an unfinished run that resumes
        from its last checkpoint; after it, a finished one."""
        metrics.rewrite(self.curriculum.rows)
        with atomic.writing(self.policy_path), atomic.replacing(self.policy_path) as tmp:
            self.learner.save(tmp, exclude=["replay_buffer"])
        with atomic.writing(self.teacher_path):
            atomic.write_text(self.teacher_path, json.dumps(self.teacher.state_dict(), indent=1))
        self.checkpoint(keep=1)
        with atomic.writing(self.output_dir / layout.MARKER_FILE):
            layout.write_marker(self.output_dir, self.iterations, self.run_config)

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
        with atomic.writing(self.output_dir / layout.CHECKPOINTS_DIR):
            return write_checkpoint(
                self.output_dir,
                self.curriculum.iteration,
                self.learner,
                state,
                self.run_config,
                keep=self.keep_checkpoints if keep is None else keep,
            )

    def _write_errors(self, path: Path | None = None) -> contextlib.AbstractContextManager:
        return write_errors(
            self.output_dir, lambda: f"at iteration {self.curriculum.iteration}", path
        )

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
        learner.load_replay_buffer(checkpoint.replay_buffer_path)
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
