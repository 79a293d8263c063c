"""The curriculum loop of SPEC §2 (Algorithm 1 of the supplement).

One SB3 ``learn`` call drives the whole run; a callback marks an iteration every ``n_step``
env steps, exactly. At each boundary the episodes that finished in the iteration go to the
teacher, the policy is evaluated every ``eval_every`` iterations, and one row is written to
``metrics.csv`` (and the same scalars to TensorBoard through SB3's logger).

A checkpoint follows each boundary at the next point where SB3's state is whole — the start
of its next rollout, after the pending transitions are stored and trained on (at most
``train_freq - 1`` steps later). Running again in the same directory resumes from the last
complete checkpoint and produces exactly the rows, and values, an uninterrupted run does.
"""

from __future__ import annotations

import contextlib
import csv
import json
import logging
import math
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from rmsprl import atomic, limits, run_files
from rmsprl.checkpoint import Checkpoint, latest_checkpoint, write_checkpoint
from rmsprl.episodes import CurriculumWrapper
from rmsprl.errors import ConfigError, RunError
from rmsprl.evaluation import Evaluator
from rmsprl.run_directory import FINISHED, StartPlan, plan_start, prepare
from rmsprl.teachers import Teacher

log = logging.getLogger(__name__)

BASE_COLUMNS = (
    "iteration",
    "env_steps",
    "wall_s",
    "n_episodes",
    "train_return",
    "train_success",
    "eval_success",
    "eval_return",
    "kl_to_target",
    "alpha",
    "update_ok",
    "failed_updates",
    "skipped_updates",
    "teacher_update_s",
    "eval_s",
)
# Wall-clock columns: they vary run to run; everything else is a function of config and seed.
TIMING_COLUMNS = ("wall_s", "teacher_update_s", "eval_s")


def metric_columns(context_dim: int) -> list[str]:
    """The header of ``metrics.csv`` for a context space of ``context_dim`` coordinates."""
    per_coordinate = [f"teacher_mean_{i}" for i in range(context_dim)]
    per_coordinate += [f"teacher_std_{i}" for i in range(context_dim)]
    return [*BASE_COLUMNS, *per_coordinate]


class CurriculumRunner:
    """Trains ``learner`` on the contexts ``teacher`` picks: ``iterations`` × ``n_step`` steps."""

    def __init__(
        self,
        learner: BaseAlgorithm,
        teacher: Teacher,
        train_env: CurriculumWrapper,
        evaluator: Evaluator,
        output_dir: str | Path,
        *,
        run_config: dict[str, Any],
        n_step: int,
        iterations: int,
        eval_every: int,
        keep_checkpoints: int = 2,
        progress_bar: bool = True,
    ) -> None:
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
        self.learner = learner
        self.teacher = teacher
        self.train_env = train_env
        self.evaluator = evaluator
        self.output_dir = Path(output_dir)
        self.run_config = run_config
        self.n_step = n_step
        self.iterations = iterations
        self.eval_every = eval_every
        self.keep_checkpoints = keep_checkpoints
        self.progress_bar = progress_bar
        self.columns = [*metric_columns(teacher.context_dim), *teacher.extra_metric_names()]
        self.rows: list[dict[str, Any]] = []
        self.iteration = 0
        self._checkpoint_due = False
        self._wall_offset = 0.0

    @property
    def metrics_path(self) -> Path:
        return self.output_dir / run_files.METRICS_FILE

    @property
    def policy_path(self) -> Path:
        return self.output_dir / run_files.POLICY_FILE

    @property
    def teacher_path(self) -> Path:
        return self.output_dir / run_files.TEACHER_FILE

    def plan(self) -> StartPlan:
        """What running in this directory will do (start, resume, nothing), deciding by reading
        only; raises a one-line ConfigError (CheckpointError) when the start must be refused."""
        return plan_start(self.output_dir, self.run_config, self.iterations)

    def run(self, plan: StartPlan | None = None) -> list[dict[str, Any]]:
        """Run (or resume, or recognise as finished) every iteration; return the metrics rows.

        ``plan`` is :meth:`plan`'s answer, when the caller has asked already.
        """
        self.output_dir.mkdir(parents=True, exist_ok=True)
        plan = self.plan() if plan is None else plan
        with self._disk_errors(self.output_dir):
            prepare(self.output_dir, plan, self.run_config, self.iterations)
        if plan.kind == FINISHED:
            log.info("%s already holds this finished run; nothing to do", self.output_dir)
            return _read_rows(self.metrics_path)
        if plan.checkpoint is not None:
            self.restore(plan.checkpoint)
            log.info(
                "resuming from %s (iteration %d of %d)",
                plan.checkpoint.path,
                self.iteration,
                self.iterations,
            )
        self.learner.set_logger(configure(str(self.output_dir / "tensorboard"), ["tensorboard"]))
        total = self.iterations * self.n_step
        self._start = time.perf_counter()
        with self._disk_errors(self.metrics_path):
            self._write_all_rows()
        with (
            self.metrics_path.open("a", newline="") as metrics_file,
            logging_redirect_tqdm(),
            tqdm(
                total=total,
                initial=self.learner.num_timesteps,
                unit="step",
                disable=None if self.progress_bar else True,
                dynamic_ncols=True,
            ) as bar,
        ):
            self._writer = csv.DictWriter(
                metrics_file, self.columns, restval="", extrasaction="ignore"
            )
            self._metrics_file = metrics_file
            self._bar = bar
            fresh = self.learner.num_timesteps == 0
            self.learner.learn(
                total - self.learner.num_timesteps,
                callback=_IterationCallback(self),
                log_interval=None,
                reset_num_timesteps=fresh,
            )
        self._write_final_results()
        self.evaluator.close()
        log.info("results in %s", self.output_dir)
        return self.rows

    def _write_final_results(self) -> None:
        """The final files, each atomically, then the marker that makes the run finished, then
        the checkpoints go. A kill or a full disk before the marker leaves an unfinished run
        that resumes from its last checkpoint; after it, a finished one."""
        with self._disk_errors(self.metrics_path):
            self._write_all_rows()
        with self._disk_errors(self.policy_path), atomic.replacing(self.policy_path) as tmp:
            self.learner.save(tmp, exclude=["replay_buffer"])
        with self._disk_errors(self.teacher_path):
            atomic.write_text(self.teacher_path, json.dumps(self.teacher.state_dict(), indent=1))
        with self._disk_errors(self.output_dir / run_files.MARKER_FILE):
            run_files.write_marker(self.output_dir, self.iterations, self.run_config)
        # Finished: the final policy, teacher and metrics are what stays.
        shutil.rmtree(self.output_dir / run_files.CHECKPOINTS_DIR, ignore_errors=True)

    def end_iteration(self, env_steps: int) -> None:
        """Hand the iteration's episodes to the teacher, evaluate, and write one metrics row."""
        self.iteration += 1
        episodes = self.train_env.pop_finished()
        row: dict[str, Any] = {
            "iteration": self.iteration,
            "env_steps": env_steps,
            "n_episodes": len(episodes),
            "train_return": _mean([e.discounted_return for e in episodes]),
            "train_success": _mean([float(e.success) for e in episodes]),
        }
        start = time.perf_counter()
        row.update(self.teacher.update(episodes))
        row["teacher_update_s"] = time.perf_counter() - start
        row.update(self.teacher.metrics())
        if self.iteration % self.eval_every == 0 or self.iteration == self.iterations:
            start = time.perf_counter()
            row.update(self.evaluator.evaluate(self.learner))
            row["eval_s"] = time.perf_counter() - start
        row["wall_s"] = self._wall_offset + time.perf_counter() - self._start
        self.rows.append(row)
        with self._disk_errors(self.metrics_path):
            self._writer.writerow({k: _csv_value(v) for k, v in row.items()})
            self._metrics_file.flush()
        self._checkpoint_due = self.iteration < self.iterations
        for key, value in row.items():
            if key != "iteration" and isinstance(value, int | float) and math.isfinite(value):
                self.learner.logger.record(f"curriculum/{key}", value)
        self.learner.logger.dump(step=env_steps)
        log.info(self._summary(row))

    def checkpoint(self) -> Path:
        """Write a checkpoint of the whole run as it stands (called between SB3 rollouts)."""
        self._checkpoint_due = False
        state = {
            "env": self.learner.get_env(),
            "teacher": self.teacher.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": np.random.get_state(),  # noqa: NPY002  (SB3's replay sampling uses it)
            "rows": self.rows,
            "wall_s": self._wall_offset + time.perf_counter() - self._start,
        }
        with self._disk_errors(self.output_dir / run_files.CHECKPOINTS_DIR):
            return write_checkpoint(
                self.output_dir,
                self.iteration,
                self.learner,
                state,
                self.run_config,
                keep=self.keep_checkpoints,
            )

    @contextlib.contextmanager
    def _disk_errors(self, path: Path) -> Iterator[None]:
        """Turn a failed write (full disk, read-only directory) into one clear RunError."""
        try:
            yield
        except OSError as err:
            last = latest_checkpoint(self.output_dir)
            kept = (
                f"the last complete checkpoint, {last.name}, is intact"
                if last
                else "no checkpoint yet"
            )
            raise RunError(
                f"cannot write {path} ({err.strerror or err}) at iteration {self.iteration}; "
                f"{kept}: make room or fix permissions, then rerun the same command to resume"
            ) from None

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
        self.iteration = checkpoint.iteration
        self.rows = list(state["rows"])
        self._wall_offset = float(state["wall_s"])

    def _write_all_rows(self) -> None:
        """(Re)write ``metrics.csv`` with the rows so far, atomically and durably."""
        with atomic.replacing(self.metrics_path) as tmp, tmp.open("w", newline="") as f:
            writer = csv.DictWriter(f, self.columns, restval="", extrasaction="ignore")
            writer.writeheader()
            for row in self.rows:
                writer.writerow({k: _csv_value(v) for k, v in row.items()})

    def _summary(self, row: dict[str, Any]) -> str:
        dim = self.teacher.context_dim
        mean = ", ".join(f"{row[f'teacher_mean_{i}']:.2f}" for i in range(dim))
        std = ", ".join(f"{row[f'teacher_std_{i}']:.2f}" for i in range(dim))
        parts = [
            f"iter {self.iteration:>4}/{self.iterations}",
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


class _IterationCallback(BaseCallback):
    """Marks iteration boundaries inside SB3's step loop (one modulo per env step)."""

    def __init__(self, runner: CurriculumRunner) -> None:
        super().__init__()
        self.runner = runner
        self._shown = runner.learner.num_timesteps

    def _on_step(self) -> bool:
        steps = self.num_timesteps
        if steps - self._shown >= 256:
            self.runner._bar.update(steps - self._shown)
            self._shown = steps
        if steps % self.runner.n_step == 0:
            self.runner.end_iteration(steps)
        return True

    def _on_rollout_start(self) -> None:
        if self.runner._checkpoint_due:
            self.runner.checkpoint()


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def _read_rows(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [{k: _parse(v) for k, v in row.items() if v != ""} for row in csv.DictReader(f)]


def _parse(text: str) -> int | float:
    try:
        return int(text)
    except ValueError:
        return float(text)


def _csv_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return ""
    return value
