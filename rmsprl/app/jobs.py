"""A job's life, for every driver of a run: accept, start, finish, fail.

``python -m rmsprl`` (:mod:`rmsprl.__main__`) runs one job per process, the seed-groups
launcher (:mod:`rmsprl.app.seed_group_jobs`) several seeds' jobs in one; both go through these
steps, so that a job ends the same way whichever ran it:

- **accept**: :func:`check` — every check of a start, the config's and the run directory's,
  nothing written; a refusal is :class:`RunFailed` with exit code 2 (:func:`refusals`) and
  :func:`record_refusal` keeps it where no run is;
- **start**: :func:`exclusive` (the run directory's lock), :func:`record_start` (Hydra's
  metadata, the provenance), :func:`log_start`, :func:`start_tracking` (the run's MLflow or
  W&B run, :mod:`rmsprl.app.tracking`: a row writer, finished or ended with the job);
- **finish**: :func:`final_return`, the job's result for a sweeper;
- **fail**: :func:`stopped` (a run error as exit code 3), :func:`record_failure`.

Importing this module registers the resolvers the app's configs use and the schemas they
extend, so that a launcher's worker process resolves a job's config as the app does. Nothing
heavy is imported: torch, SB3, the envs and JAX come with :mod:`rmsprl.app.build`, once the config
has passed the checks that need none of them.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from rmsprl import schema
from rmsprl.app import cli_help
from rmsprl.config_errors import field_as_written
from rmsprl.errors import ConfigError, RunError
from rmsprl.learners.devices import describe as describe_device
from rmsprl.learners.devices import package_version
from rmsprl.rundir import atomic, hydra_run, layout, planning
from rmsprl.rundir.checkpoint import CheckpointError
from rmsprl.rundir.layout import (
    BEFORE_A_RUN,
    FAILURE_FILE,
    LOCK_FILE,
    PROVENANCE_FILE,
    foreign_entries,
)
from rmsprl.rundir.planning import FINISHED, StartPlan
from rmsprl.rundir.provenance import git_commit

if TYPE_CHECKING:
    from rmsprl.app.tracking import TrackedRun
    from rmsprl.loop.driver import Runner

log = logging.getLogger("rmsprl")

# hydra.run.dir and hydra.sweep.subdir: a run's directory, laid out by rmsprl.rundir.layout.
OmegaConf.register_new_resolver("rmsprl_run_path", layout.run_path, replace=True)
# --help's text (conf/hydra/help/rmsprl.yaml).
OmegaConf.register_new_resolver("rmsprl_help", cli_help.help_text, replace=True)
# The schemas the config files extend (defaults: - /schema/<group>/<name>).
schema.register_configs()


class RunFailed(Exception):
    """A run stopped on bad input (exit code 2) or on a run error (exit code 3).

    A single run exits with ``code``; in a multirun the exception is the job's result, so that
    Hydra's launchers record the job as failed and run the others (``sys.exit`` would end the
    whole sweep).
    """

    def __init__(self, code: int, message: str) -> None:
        super().__init__(code, message)  # both in ``args``: submitit pickles job results
        self.code = code

    def __str__(self) -> str:
        return str(self.args[1])


@contextlib.contextmanager
def refusals(cfg: DictConfig) -> Iterator[None]:
    """A refused start as :class:`RunFailed` (exit code 2): one line naming the field as the
    user wrote it, or what in the run directory stops the start."""
    try:
        yield
    except CheckpointError as err:
        raise RunFailed(2, f"cannot resume: {err}") from None
    except ConfigError as err:
        raise RunFailed(
            2, f"invalid config: {field_as_written(cfg, err.field)}: {err.message}"
        ) from None


def check(cfg: DictConfig, output_dir: Path) -> tuple[Runner, StartPlan]:
    """Every check of a start, the config's and the run directory's; nothing is written.

    Raises :class:`RunFailed` (exit code 2), see :func:`refusals`.
    """
    with refusals(cfg):
        schema.check(cfg)
        from rmsprl.app import build  # the heavy imports, only for a config that passed

        build.build_tracker(cfg)  # a tracking backend that is not installed: refused now
        runner = build.build_runner(cfg, output_dir)
        return runner, runner.plan()


def record_refusal(cfg: DictConfig, output_dir: Path, err: RunFailed) -> None:
    """A directory that holds a run, or files rmsprl did not write, stays exactly as it was.
    One that holds neither (a sweep's new job) records the refusal, for the reports."""
    if not planning.holds_a_run(output_dir) and not foreign_entries(output_dir, BEFORE_A_RUN):
        with contextlib.suppress(OSError):
            hydra_run.write_metadata(output_dir, cfg)
        record_failure(output_dir, err.code, str(err))


def record_start(cfg: DictConfig, output_dir: Path, plan: StartPlan) -> None:
    """What an accepted start writes first: Hydra's metadata and the provenance of a run that
    is not finished; no failure record of an earlier attempt stays."""
    with contextlib.suppress(OSError):
        (output_dir / FAILURE_FILE).unlink(missing_ok=True)  # this attempt's outcome replaces it
    if plan.kind != FINISHED:
        hydra_run.write_metadata(output_dir, cfg)
        if not (output_dir / PROVENANCE_FILE).exists():
            # The code that started the run, for the reports made from it (rmsprl.analysis).
            provenance = json.dumps(
                {"commit": git_commit(), "version": package_version(), "device": _device(cfg)}
            )
            provenance += "\n"
            atomic.write_text(output_dir / PROVENANCE_FILE, provenance)


def run(cfg: DictConfig, output_dir: Path, runner: Runner, plan: StartPlan) -> float:
    """Run (or resume, or find finished) one accepted run; return its final evaluation return.

    The return value is what a sweeper that optimises (Optuna) records for the job.
    """
    record_start(cfg, output_dir, plan)
    log_start(cfg, output_dir, runner.iterations, runner.n_step)
    tracked = start_tracking(cfg, output_dir, plan)
    try:
        rows = runner.run(plan, writers=[tracked.write])
    except RunError as err:
        tracked.end(failed=True)
        raise stopped(err) from None
    except BaseException as err:
        tracked.end(failed=not isinstance(err, KeyboardInterrupt))
        raise
    tracked.finish(rows, output_dir)
    return final_return(rows)


def start_tracking(cfg: DictConfig, output_dir: Path, plan: StartPlan) -> TrackedRun:
    """The run's tracked run (``tracking=``), opened or continued, holding the rows the run
    has so far (a resumed run's, from its checkpoint)."""
    from rmsprl.app import build

    rows = plan.checkpoint.state.get("rows", []) if plan.checkpoint is not None else []
    return build.build_tracker(cfg).start(
        output_dir, build.run_config(cfg), build.tracking_labels(cfg, output_dir), rows
    )


def stopped(err: RunError) -> RunFailed:
    """A run that stopped on an error it reports (a diverged loss, a full disk) as the job's
    failure: exit code 3, one line."""
    return RunFailed(3, f"run stopped: {err}")


def log_start(cfg: DictConfig, output_dir: Path, iterations: int, n_step: int) -> None:
    choices = HydraConfig.get().runtime.choices
    log.info(
        "case %s | teacher %s | %s MDP | seed %s | %d iteration%s x %d step%s | device %s | "
        "rmsprl %s -> %s",
        choices.get("case"),
        choices.get("teacher"),
        "product" if cfg.env.get("product") else "plain",
        cfg.seed,
        iterations,
        "" if iterations == 1 else "s",
        n_step,
        "" if n_step == 1 else "s",
        _device(cfg),
        package_version(),
        output_dir,
        extra={"seed": cfg.seed},
    )


def _device(cfg: DictConfig) -> str:
    """The learner's device in words (a checked config's: torch and JAX are imported)."""
    return describe_device(cfg.learner._target_, cfg.learner.get("device"))


def final_return(rows: list[dict[str, Any]]) -> float:
    """A run's result for a sweeper: its last evaluation's return."""
    return float(rows[-1].get("eval_return", float("nan"))) if rows else float("nan")


def record_failure(output_dir: Path, code: int, error: str) -> None:
    with contextlib.suppress(OSError):  # an unwritable directory is already the error reported
        record = json.dumps({"exit_code": code, "error": error})
        atomic.write_text(output_dir / FAILURE_FILE, record)


@contextlib.contextmanager
def exclusive(output_dir: Path) -> Iterator[None]:
    """Hold the run directory's lock: a second process on the same run waits for the first.

    Two figure targets (or two launches of one) can need the same run; the second then finds
    it finished, or resumes it, instead of writing into it at the same time.
    """
    with (output_dir / LOCK_FILE).open("a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            log.info("%s is being run by another process; waiting for it", output_dir)
            fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


_WATCHED: set[int] = set()  # the parents this process's watch threads watch


def end_with(parent_pid: int, poll_s: float = 1.0) -> None:
    """In a worker process (a parallel launcher's): end this process (SIGTERM) once the
    process that launched it is gone, so that a killed sweep leaves no worker training on as
    an orphan. Its runs stop as a kill stops them: at their last checkpoint, resumable. One
    watch per process (a reused worker is asked again for each task)."""
    if parent_pid in _WATCHED:
        return
    _WATCHED.add(parent_pid)
    started_under = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != started_under or not _alive(parent_pid):
                log.error("the sweep's process %d is gone; this worker stops", parent_pid)
                os.kill(os.getpid(), signal.SIGTERM)
                return

    threading.Thread(target=watch, name="rmsprl-end-with-parent", daemon=True).start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True
