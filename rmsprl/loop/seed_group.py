"""The curriculum loop of SPEC §2 for the seeds of one setting at once, in lockstep.

Every seed of a setting takes exactly ``n_step`` env steps per iteration, so a group of seeds can
share each call to the learner: one batched action for all seeds' observations, one batched gradient
step for all seeds' networks (:class:`rmsprl.learners.batched_sac.SeedBatchedSAC`). Everything else
is each seed's own, and the single run's: its teacher, its env and
:class:`~rmsprl.teachers.episodes.CurriculumWrapper`, its evaluator, its
:class:`~rmsprl.loop.curriculum.CurriculumIteration` (Algorithm 1's iteration end) and its run
directory, written by the same :class:`~rmsprl.loop.life.RunLife` as a single run's (and the
row writers of :mod:`rmsprl.loop.callbacks`), so that the reports read a group's runs as they
read single runs.

Per lockstep step (SB3's ``collect_rollouts`` for one env): the learner acts for every seed;
each env steps, and an episode that ends is reset at once (the final observation is what is
stored, SB3's ``terminal_observation``; :class:`~rmsprl.loop.lockstep.LockstepEnvs` steps the
two-door grid's envs as arrays); the transitions are stored; every ``n_step`` steps each
seed's iteration ends (the evaluation, when due, runs all seeds' policies together,
:func:`rmsprl.loop.evaluation.evaluate_together`); then the learner trains when SB3's schedule says
so. That order is SB3's: its callback ends an iteration in ``on_step``, before the gradient step
of the rollout that step completes. Given the same random numbers, a seed's run is SB3's SAC's
run (``tests/test_batched_sac.py``, ``test_a_run_is_sb3_sacs_given_the_same_random_numbers``).

Checkpoints are per seed, at every iteration boundary but the last, in each seed's own
``checkpoints/``: the seed's slice of the learner (its networks, optimiser states, α, random
keys and replay buffer, as ``.npz`` under the single run's file names), its env chain mid-episode
with its current observation, its teacher and its rows. A group resumes from the newest
iteration all its seeds have a checkpoint of; seeds that cannot join it (a seed added later, a
seed with no checkpoint of that iteration) run as a group of their own.
"""

from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from stable_baselines3.common.logger import Logger, configure
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from rmsprl.errors import ConfigError, require
from rmsprl.loop.callbacks import IterationLog, LoggerScalars, RowWriter, run_summary, write_hparams
from rmsprl.loop.collect import collect_step
from rmsprl.loop.curriculum import CurriculumIteration, resumed_progress
from rmsprl.loop.driver import SeedRun
from rmsprl.loop.evaluation import evaluate_together
from rmsprl.loop.life import RunLife, check_schedule
from rmsprl.loop.lockstep import LockstepEnvs
from rmsprl.rundir import atomic, layout
from rmsprl.rundir.checkpoint import (
    Checkpoint,
    checkpoint_root,
    read_checkpoint,
)
from rmsprl.rundir.layout import CHECKPOINT_PREFIX, MetricsWriter, metric_columns
from rmsprl.rundir.planning import RESUME, StartPlan
from rmsprl.teachers import Teacher
from rmsprl.teachers.episodes import CurriculumWrapper

log = logging.getLogger(__name__)

# How often the progress bar moves, in lockstep steps.
_BAR_EVERY = 256


class _SeedFiles:
    """A seed's learner state in a checkpoint's two learner files (``.npz`` contents): what
    :func:`rmsprl.rundir.checkpoint.write_checkpoint` calls ``save`` and ``save_replay_buffer``
    on."""

    def __init__(self, state: dict[str, np.ndarray]) -> None:
        self.state = state

    def save(self, path: Path) -> None:
        self._write(path, lambda name: not name.startswith("buffers/"))

    def save_replay_buffer(self, path: Path) -> None:
        self._write(path, lambda name: name.startswith("buffers/"))

    def _write(self, path: Path, keep: Callable[[str], bool]) -> None:
        with open(path, "wb") as f:
            np.savez(f, **{k: v for k, v in self.state.items() if keep(k)})

    @staticmethod
    def load(checkpoint: Checkpoint) -> dict[str, np.ndarray]:
        state: dict[str, np.ndarray] = {}
        for path in (checkpoint.learner_path, checkpoint.replay_buffer_path):
            with np.load(path) as data:
                state.update({name: data[name] for name in data.files})
        return state


def read_seed_state(checkpoint: Checkpoint) -> dict[str, np.ndarray]:
    """A seed's learner state from one of its checkpoints, for
    :meth:`rmsprl.learners.batched_sac.SeedBatchedSAC.load_seed_state_dicts` (``rmsprl-play`` reads
    a seed group's checkpoints with it)."""
    return _SeedFiles.load(checkpoint)


@dataclass
class _Member:
    """A seed in the lockstep loop: its run, curriculum, writers and current observation."""

    index: int
    run: SeedRun
    curriculum: CurriculumIteration
    obs: np.ndarray
    env: CurriculumWrapper
    life: RunLife
    logger: Logger | None = None
    metrics: MetricsWriter | None = None


class SeedGroupRunner:
    """Trains one seed-batched learner on ``runs`` (one per seed), ``iterations`` × ``n_step``
    env steps each, and writes each seed's run directory as a single run writes its own.

    ``make_learner(observation_space=, action_space=, n_seeds=, seeds=)`` builds the learner
    (a partial :class:`rmsprl.learners.batched_sac.SeedBatchedSAC` with the case's settings).
    """

    groups_seeds: ClassVar[bool] = True

    @staticmethod
    def learner_for(runs: Sequence[SeedRun], make_learner: Callable[..., Any]) -> Any:
        """The group's learner: ``make_learner(observation_space=, action_space=, n_seeds=,
        seeds=)``, one set of networks per seed of ``runs``."""
        env = runs[0].train_env
        return make_learner(
            observation_space=env.observation_space,
            action_space=env.action_space,
            n_seeds=len(runs),
            seeds=[r.seed for r in runs],
        )

    def __init__(
        self,
        runs: Sequence[SeedRun],
        make_learner: Callable[..., Any],
        *,
        n_step: int,
        iterations: int,
        eval_every: int,
        keep_checkpoints: int = 2,
        progress_bar: bool = True,
        learner: Any = None,
    ) -> None:
        check_schedule(n_step, iterations, eval_every, keep_checkpoints)
        runs = list(runs)
        require(len(runs) >= 1, "runs", "needs at least one seed")
        seeds = [r.seed for r in runs]
        require(len(set(seeds)) == len(seeds), "seed", f"repeats in the group: {seeds}")
        dirs = [r.output_dir.resolve() for r in runs]
        require(len(set(dirs)) == len(dirs), "output_dir", "two seeds share a run directory")
        first = runs[0].train_env
        for r in runs[1:]:
            require(
                r.train_env.observation_space == first.observation_space
                and r.train_env.action_space == first.action_space,
                "env",
                f"seed {r.seed}'s spaces differ from seed {runs[0].seed}'s",
            )
        check_runs(runs)
        self.runs = runs
        self.make_learner = make_learner
        self.n_step = n_step
        self.iterations = iterations
        self.eval_every = eval_every
        self.keep_checkpoints = keep_checkpoints
        self.progress_bar = progress_bar
        self.lives = [
            RunLife(r.output_dir, r.run_config, iterations, keep_checkpoints, _seed_label(r))
            for r in runs
        ]
        # The whole group's learner, when the caller built it (to check its settings early).
        self.learner = learner

    def plan_all(self) -> list[StartPlan]:
        """Each seed's start (fresh, resume, finished), deciding by reading only; raises the
        first seed's one-line ConfigError (CheckpointError) when a start must be refused."""
        return [life.plan() for life in self.lives]

    def run_all(self, plans: Sequence[StartPlan] | None = None) -> list[list[dict[str, Any]]]:
        """Run (or resume, or find finished) every seed; return each seed's metrics rows."""
        for r in self.runs:
            r.output_dir.mkdir(parents=True, exist_ok=True)
        plans = self.plan_all() if plans is None else list(plans)
        results: dict[int, list[dict[str, Any]]] = {}
        pending: list[tuple[int, Checkpoint | None]] = []
        for i, (life, plan) in enumerate(zip(self.lives, plans, strict=True)):
            if (finished := life.prepare(plan)) is not None:
                results[i] = finished
            else:
                pending.append((i, plan.checkpoint if plan.kind == RESUME else None))
        for members in _resume_groups(self.runs, pending):
            results.update(self._run_lockstep(members))
        return [results[i] for i in range(len(self.runs))]

    # ---------------------------------------- a group of one seed is a Runner (one run dir)

    def plan(self) -> StartPlan:
        """As :meth:`rmsprl.loop.runner.CurriculumRunner.plan`, for a group of one seed
        (``python -m rmsprl learner=batched_sac``)."""
        self._require_one_seed()
        return self.plan_all()[0]

    def run(
        self, plan: StartPlan | None = None, writers: Sequence[RowWriter] = ()
    ) -> list[dict[str, Any]]:
        """As :meth:`rmsprl.loop.runner.CurriculumRunner.run`, for a group of one seed:
        ``writers`` get each row after the run's own, before the iteration's checkpoint."""
        self._require_one_seed()
        self.runs[0].writers.extend(writers)
        return self.run_all(None if plan is None else [plan])[0]

    def _require_one_seed(self) -> None:
        require(
            len(self.runs) == 1,
            "runs",
            f"holds {len(self.runs)} seeds; plan_all and run_all run a group of several",
        )

    # ------------------------------------------------------------------ the lockstep loop

    def _run_lockstep(
        self, starts: list[tuple[int, Checkpoint | None]]
    ) -> dict[int, list[dict[str, Any]]]:
        runs = [self.runs[i] for i, _ in starts]
        seeds = tuple(r.seed for r in runs)
        if (
            self.learner is None
            or tuple(self.learner.seeds) != seeds
            or self.learner.num_timesteps.any()
        ):
            self.learner = self.learner_for(runs, self.make_learner)
        learner = self.learner
        members = [
            self._member(k, self.runs[i], c, self.lives[i]) for k, (i, c) in enumerate(starts)
        ]
        if starts[0][1] is not None:
            learner.load_seed_state_dicts([_SeedFiles.load(c) for _, c in starts])
            log.info(
                "resuming seeds %s from iteration %d of %d",
                [r.seed for r in runs],
                starts[0][1].iteration,
                self.iterations,
            )
        total = self.iterations * self.n_step
        step = int(learner.num_timesteps[0])
        iteration_logs = [IterationLog(r.teacher.context_dim, self.iterations) for r in runs]
        with contextlib.ExitStack() as stack:
            stack.enter_context(self._write_errors_of(members))
            for m in members:
                events = m.run.output_dir / layout.TENSORBOARD_DIR
                m.logger = configure(str(events), ["tensorboard"])
                m.metrics = stack.enter_context(
                    contextlib.closing(m.life.metrics(_columns(m.run.teacher), m.curriculum.rows))
                )
                m.curriculum.start_clock()
            stack.enter_context(logging_redirect_tqdm())
            bar = stack.enter_context(
                tqdm(
                    total=total * len(members),
                    initial=step * len(members),
                    unit="step",
                    disable=None if self.progress_bar else True,
                    dynamic_ncols=True,
                )
            )
            envs = LockstepEnvs([m.env for m in members], np.stack([m.obs for m in members]))
            losses: dict[str, np.ndarray] = {}
            while step < total:
                collect_step(learner, envs)
                step += 1
                iteration_ends = step % self.n_step == 0
                # ALGO LOGIC: SB3 ends an iteration in its callback's on_step, before the
                # gradient step of the rollout that step completes: its teacher update and
                # evaluation see the policy as it was before that step's update.
                if iteration_ends:
                    self._end_iteration(members, step, losses, iteration_logs)
                if learner.train_due():
                    losses = learner.train()
                if iteration_ends and members[0].curriculum.iteration < self.iterations:
                    self._sync(members, envs)
                    for m in members:  # after the update: a resumed group goes on from here
                        self._checkpoint(m)
                if step % _BAR_EVERY == 0:
                    bar.update(_BAR_EVERY * len(members))
            bar.update(bar.total - bar.n)
            self._sync(members, envs)
            for m in members:
                self._write_final_results(m)
        for r, m in zip(runs, members, strict=True):
            r.evaluator.close()
            summary = run_summary(m.curriculum.rows, r.output_dir, r.teacher.context_dim)
            log.info("%s", summary, extra={"seed": r.seed})
        return {i: m.curriculum.rows for (i, _), m in zip(starts, members, strict=True)}

    @staticmethod
    def _sync(members: list[_Member], envs: LockstepEnvs) -> None:
        """Each seed's env chain and current observation, as its checkpoint pickles them."""
        envs.sync()
        for m, obs in zip(members, envs.obs, strict=True):
            m.obs = obs.copy()

    def _member(
        self, k: int, run: SeedRun, checkpoint: Checkpoint | None, life: RunLife
    ) -> _Member:
        if checkpoint is None:
            env = run.train_env
            obs, _ = env.reset(seed=run.seed)  # SB3 seeds the first reset with the run's seed
            progress = {}
        else:
            state = checkpoint.state
            env = state["env"]
            env.bind(run.teacher.sample, run.teacher.on_episode_end)
            run.teacher.load_state_dict(state["teacher"])
            obs = state["obs"]
            progress = resumed_progress(checkpoint.iteration, state)
        curriculum = CurriculumIteration(
            run.teacher,
            env,
            run.evaluator,
            iterations=self.iterations,
            eval_every=self.eval_every,
            **progress,
        )
        return _Member(k, run, curriculum, np.asarray(obs), env, life)

    def _end_iteration(
        self,
        members: list[_Member],
        step: int,
        losses: dict[str, np.ndarray],
        iteration_logs: list[IterationLog],
    ) -> None:
        evaluations: list[dict[str, float] | None] = [None] * len(members)
        if members[0].curriculum.evaluation_due_next:
            start = time.perf_counter()
            deterministic = members[0].run.evaluator.deterministic
            # ALGO LOGIC: every seed's policy on the target's fixed contexts (SPEC §5), at once
            results = evaluate_together(
                [m.run.evaluator for m in members],
                lambda obs, active: self.learner.predict_all(obs, deterministic, active.any(1)),
            )
            eval_s = time.perf_counter() - start  # the group's evaluation, on every row
            evaluations = [{**result, "eval_s": eval_s} for result in results]
        for m, evaluation, iteration_log in zip(members, evaluations, iteration_logs, strict=True):
            row = m.curriculum.end(step, evaluation=evaluation)
            m.metrics.write(row)
            for name, values in losses.items():
                m.logger.record(f"train/{name}", float(values[m.index]))
            LoggerScalars(m.logger).write(row)
            log.info(
                "seed %d | %s", m.run.seed, iteration_log.line(row), extra={"seed": m.run.seed}
            )
            for write in m.run.writers:
                write(row)

    def _checkpoint(self, m: _Member, keep: int | None = None) -> Path:
        state = {
            "env": m.env,
            "obs": m.obs,
            "teacher": m.run.teacher.state_dict(),
            "rows": m.curriculum.rows,
            "wall_s": m.curriculum.wall_s,
        }
        files = _SeedFiles(self.learner.seed_state_dict(m.index))
        return m.life.checkpoint(m.curriculum.iteration, files, state, keep)

    def _write_final_results(self, m: _Member) -> None:
        """The seed's final files, checkpoint and marker (:meth:`RunLife.finish`, as a single
        run's); ``policy.zip`` is the seed's networks as an SB3 SAC model (``SAC.load`` reads
        it)."""
        m.life.finish(
            m.metrics,
            m.curriculum.rows,
            lambda path: self.learner.save_sb3(m.index, path, m.env),
            m.run.teacher.state_dict(),
            lambda: self._checkpoint(m, keep=1),
        )
        write_hparams(m.logger, m.run.run_config, m.curriculum.rows, m.run.labels)

    @contextlib.contextmanager
    def _write_errors_of(self, members: list[_Member]) -> Iterator[None]:
        """A failed write in the loop, reported for the seed whose file it is."""
        try:
            yield
        except atomic.WriteError as err:
            path = Path(err.path).resolve()
            for m in members:
                if m.run.output_dir.resolve() in path.parents:
                    with m.life.write_errors():
                        raise
            raise


def _seed_label(run: SeedRun) -> Callable[[], str]:
    """Where a failed write's message says the run was: its seed."""
    return lambda: f"(seed {run.seed})"


def _columns(teacher: Teacher) -> list[str]:
    return [*metric_columns(teacher.context_dim), *teacher.extra_metric_names()]


def _resume_groups(
    runs: Sequence[SeedRun], pending: list[tuple[int, Checkpoint | None]]
) -> list[list[tuple[int, Checkpoint | None]]]:
    """The pending seeds in lockstep groups of one start iteration each: fresh seeds together;
    resuming seeds from the oldest newest-checkpoint among them, each seed that still has a
    checkpoint of that iteration joining it (so that a group killed while it wrote its seeds'
    checkpoints resumes as one group); any other seed in a group of its own iteration."""
    fresh = [(i, None) for i, c in pending if c is None]
    resuming = [(i, c) for i, c in pending if c is not None]
    groups: list[list[tuple[int, Checkpoint | None]]] = [fresh] if fresh else []
    while resuming:
        oldest = min(c.iteration for _, c in resuming)
        joined, rest = [], []
        for i, c in resuming:
            path = checkpoint_root(runs[i].output_dir) / f"{CHECKPOINT_PREFIX}{oldest:06d}"
            if c.iteration == oldest:
                joined.append((i, c))
            elif path.is_dir():
                joined.append((i, read_checkpoint(path)))
            else:
                rest.append((i, c))
        groups.append(joined)
        resuming = rest
    return groups


def check_runs(runs: Sequence[SeedRun]) -> None:
    """The group's runs must differ in their seed only (checked on their configs)."""
    first = {k: v for k, v in runs[0].run_config.items() if k != "seed"}
    for r in runs[1:]:
        other = {k: v for k, v in r.run_config.items() if k != "seed"}
        if other != first:
            raise ConfigError("seed", f"seed {r.seed}'s config differs from seed {runs[0].seed}'s")
