"""A multirun's jobs as seed groups: what ``hydra/launcher=seed_groups`` does with them.

``python -m rmsprl -m learner=batched_sac seed=range(1,11) hydra/launcher=seed_groups`` hands
the launcher one job per seed. :func:`group_jobs` puts the jobs whose configs differ only in
``seed`` into one group (at most ``max_seeds`` each) when their runner trains seeds in lockstep
(:func:`rmsprl.app.build.groups_seeds`); every other job is a group of its own, run as the
basic launcher runs it. :func:`run_group` runs one group as ``python -m rmsprl`` runs one job,
through the same steps of a job's life (:mod:`rmsprl.app.jobs`), for each of its seeds: the same
checks and one-line refusals (a refused seed fails alone, the others run), the run directory's
lock, Hydra's metadata, the log file (each seed's ``rmsprl.log`` holds the group's lines and
its own seed's), the failure record, and a :class:`~hydra.core.utils.JobReturn` per job with
the run's final evaluation return.
"""

from __future__ import annotations

import contextlib
import copy
import json
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, JobRuntime, JobStatus, configure_log, run_job
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf, open_dict, read_write

from rmsprl.app import build
from rmsprl.app import jobs as lifecycle
from rmsprl.app.tracking import TrackedRun
from rmsprl.errors import RunError
from rmsprl.loop.driver import SeedRun
from rmsprl.rundir import hydra_run, layout
from rmsprl.rundir.planning import plan_start

log = logging.getLogger(__name__)


def group_jobs(configs: Sequence[DictConfig], max_seeds: int) -> list[list[int]]:
    """The jobs (their indices in ``configs``, the sweep configs) in groups: those that differ
    only in ``seed`` together, by seed, ``max_seeds`` at most per group, when their runner
    trains seeds in lockstep; every other job alone. In the order of their first job."""
    groups: dict[str, list[int]] = {}
    for i, cfg in enumerate(configs):
        task = _task_config(cfg)
        if build.groups_seeds(task):
            setting = OmegaConf.to_container(task, resolve=True)
            setting.pop("seed")
            key = json.dumps(setting, sort_keys=True, default=str)
        else:
            key = f"job {i}"
        groups.setdefault(key, []).append(i)
    out: list[list[int]] = []
    for members in groups.values():
        members.sort(key=lambda i: configs[i].seed)
        # A seed asked for twice (seed=1,1) is one run directory: its second job goes to a
        # later group, which finds the run finished (in one group it would wait on its own lock).
        rounds: dict[int, list[int]] = {}
        seen: dict[Any, int] = {}
        for i in members:
            k = seen[configs[i].seed] = seen.get(configs[i].seed, -1) + 1
            rounds.setdefault(k, []).append(i)
        for chunk in rounds.values():
            out += [chunk[k : k + max_seeds] for k in range(0, len(chunk), max_seeds)]
    return out


def run_group(
    configs: Sequence[DictConfig], hydra_context: HydraContext, task_function: TaskFunction
) -> list[JobReturn]:
    """Run one group of jobs (:func:`group_jobs`); one JobReturn per job, in order."""
    if len(configs) == 1 and not build.groups_seeds(_task_config(configs[0])):
        return [
            run_job(
                hydra_context=hydra_context,
                config=configs[0],
                task_function=task_function,
                job_dir_key="hydra.sweep.dir",
                job_subdir_key="hydra.sweep.subdir",
            )
        ]
    jobs = [_Job(cfg) for cfg in configs]
    configure_log(configs[0].hydra.job_logging, configs[0].hydra.verbose)  # as run_job does
    callbacks = hydra_context.callbacks
    with contextlib.ExitStack() as stack:
        for job in sorted(jobs, key=lambda j: str(j.output_dir)):  # one order: no deadlock
            stack.enter_context(lifecycle.exclusive(job.output_dir))
        for job in jobs:
            job.activate()
            callbacks.on_job_start(config=job.config, task_function=task_function)
        accepted = [job for job in jobs if job.accept()]
        if accepted:
            _run_accepted(accepted, stack)
    for job in jobs:
        job.activate()
        callbacks.on_job_end(config=job.config, job_return=job.result)
    return [job.result for job in jobs]


def _run_accepted(jobs: list[_Job], stack: contextlib.ExitStack) -> None:
    for job in jobs:
        job.activate()
        stack.enter_context(hydra_run.log_file(job.output_dir, seed=job.run.seed))
        lifecycle.record_start(job.task, job.output_dir, job.plan)
        lifecycle.log_start(
            job.task, job.output_dir, job.task.runner.iterations, job.task.runner.n_step
        )
    try:
        for job in jobs:  # each seed its own tracked run, labelled with its own job's choices
            job.activate()
            job.tracked = lifecycle.start_tracking(job.task, job.output_dir, job.plan)
            job.run.writers.append(job.tracked.write)
        with lifecycle.refusals(jobs[0].task):
            group = build.group_runner([job.parts for job in jobs])
        results = group.run_all([job.plan for job in jobs])
    except lifecycle.RunFailed as err:  # cannot happen to configs checked one by one, but for a bug
        _fail_unfinished(jobs, err)
        return
    except RunError as err:
        failed = lifecycle.stopped(err)
        log.error("%s", failed)
        _fail_unfinished(jobs, failed)
        return
    except Exception as err:
        _fail_unfinished(jobs, lifecycle.RunFailed(1, f"{type(err).__name__}: {err}"), err)
        return
    except BaseException:  # interrupted: every seed resumes, its tracked run with it
        for job in jobs:
            if job.tracked is not None:
                job.tracked.end(failed=False)
        raise
    for job, rows in zip(jobs, results, strict=True):
        job.complete(rows)


def _fail_unfinished(
    jobs: list[_Job], err: lifecycle.RunFailed, returned: BaseException | None = None
) -> None:
    """The group stopped on ``err``: its seeds whose runs had finished (their marker and
    files intact) are completed jobs, as they would be alone; the others failed."""
    for job in jobs:
        metrics = layout.read_metrics(job.output_dir / layout.METRICS_FILE)
        if layout.run_status(job.output_dir, metrics)[0] == layout.FINISHED:
            job.complete(layout.read_rows(job.output_dir / layout.METRICS_FILE))
        else:
            job.fail(err, returned)


class _Job:
    """One job of a group: its sweep config, directory, built run and its JobReturn."""

    def __init__(self, config: DictConfig) -> None:
        self.config = config
        HydraConfig.instance().set_config(config)
        output_dir = os.path.join(
            str(OmegaConf.select(config, "hydra.sweep.dir")),
            str(OmegaConf.select(config, "hydra.sweep.subdir")),
        )
        with read_write(config.hydra.runtime), open_dict(config.hydra.runtime):
            config.hydra.runtime.output_dir = os.path.abspath(output_dir)
        HydraConfig.instance().set_config(config)
        self.output_dir = Path(config.hydra.runtime.output_dir)
        self.output_dir.mkdir(parents=True, exist_ok=True)
        self.task = _task_config(config)
        self.result = JobReturn(
            overrides=OmegaConf.to_container(config.hydra.overrides.task),
            cfg=self.task,
            hydra_cfg=copy.deepcopy(HydraConfig.instance().cfg),
            working_dir=os.getcwd(),
            task_name=JobRuntime.instance().get("name"),
        )
        self.parts: tuple[SeedRun, Any, Any] | None = None
        self.plan: Any = None
        self.tracked: TrackedRun | None = None

    @property
    def run(self) -> SeedRun:
        assert self.parts is not None
        return self.parts[0]

    def activate(self) -> None:
        """This job's Hydra config is the one ``HydraConfig.get()`` answers."""
        HydraConfig.instance().set_config(self.config)

    def accept(self) -> bool:
        """Every check of this seed's start (as a single run's); False when refused."""
        self.activate()
        try:
            with lifecycle.refusals(self.task):
                build.build_tracker(self.task)  # a backend that is not installed: refused
                self.parts = build.build_seed_run(self.task, self.output_dir)
                self.plan = plan_start(
                    self.output_dir, self.run.run_config, self.task.runner.iterations
                )
        except lifecycle.RunFailed as err:
            log.error("%s", err)
            lifecycle.record_refusal(self.task, self.output_dir, err)
            self.result.return_value = err
            self.result.status = JobStatus.FAILED
            return False
        return True

    def fail(self, err: lifecycle.RunFailed, returned: BaseException | None = None) -> None:
        lifecycle.record_failure(self.output_dir, err.code, str(err))
        if self.tracked is not None:
            self.tracked.end(failed=True)
        self.result.return_value = err if returned is None else returned
        self.result.status = JobStatus.FAILED

    def complete(self, rows: list[dict[str, Any]]) -> None:
        if self.tracked is not None:
            self.tracked.finish(rows, self.output_dir)
        self.result.return_value = lifecycle.final_return(rows)
        self.result.status = JobStatus.COMPLETED


def _task_config(config: DictConfig) -> DictConfig:
    """The job's config without its ``hydra`` node (what the app's task function gets)."""
    task = copy.deepcopy(config)
    with read_write(task), open_dict(task):
        task.pop("hydra", None)
    return task
