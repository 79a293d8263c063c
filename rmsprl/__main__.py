"""Entry point: ``python -m rmsprl case=two_door teacher=rm_sprl budget=quick seed=1`` (or the
``rmsprl`` console script).

Validate → instantiate everything (:mod:`rmsprl.build`) → run → say where the results are.
Nothing below this module reads the config object: the runner, teachers, envs and learner get
plain objects. This module imports nothing heavy, so that a bad value is refused within a few
seconds; torch, SB3, the envs and JAX come with :mod:`rmsprl.build`, once the config has
passed the checks that need none of them.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import json
import logging
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import hydra
from hydra._internal.utils import run_and_report
from hydra.core.hydra_config import HydraConfig
from hydra.errors import ConfigCompositionException, MissingConfigException
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from rmsprl import atomic, cli_help, hydra_run, run_directory, run_files, schema, targets
from rmsprl.checkpoint import CheckpointError
from rmsprl.config_errors import field_as_written, first_line
from rmsprl.errors import ConfigError, RunError, full_key
from rmsprl.provenance import git_commit
from rmsprl.run_directory import FINISHED, StartPlan
from rmsprl.run_files import FAILURE_FILE, LOCK_FILE, PROVENANCE_FILE

if TYPE_CHECKING:
    from rmsprl.runner import CurriculumRunner
    from rmsprl.seed_group import OneSeedGroup

log = logging.getLogger("rmsprl")

# hydra.run.dir and hydra.sweep.subdir: a run's directory, laid out by rmsprl.run_files.
OmegaConf.register_new_resolver("rmsprl_run_path", run_files.run_path, replace=True)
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


def check(cfg: DictConfig, output_dir: Path) -> tuple[CurriculumRunner | OneSeedGroup, StartPlan]:
    """Every check of a start, the config's and the run directory's; nothing is written.

    Raises :class:`RunFailed` (exit code 2), see :func:`refusals`.
    """
    with refusals(cfg):
        schema.check(cfg)
        from rmsprl import build  # the heavy imports, only for a config that passed

        runner = build.build_runner(cfg, output_dir)
        return runner, runner.plan()


def record_refusal(cfg: DictConfig, output_dir: Path, err: RunFailed) -> None:
    """A directory that holds a run stays exactly as it was. One that holds none (a sweep's
    new job) records the refusal, for the reports."""
    if not run_directory.holds_a_run(output_dir):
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
            provenance = json.dumps({"commit": git_commit()}) + "\n"
            atomic.write_text(output_dir / PROVENANCE_FILE, provenance)


def run(
    cfg: DictConfig, output_dir: Path, runner: CurriculumRunner | OneSeedGroup, plan: StartPlan
) -> float:
    """Run (or resume, or find finished) one accepted run; return its final evaluation return.

    The return value is what a sweeper that optimises (Optuna) records for the job.
    """
    record_start(cfg, output_dir, plan)
    log_start(cfg, output_dir, runner.iterations, runner.n_step)
    try:
        rows = runner.run(plan)
    except RunError as err:
        raise RunFailed(3, f"run stopped: {err}") from None
    return final_return(rows)


def log_start(cfg: DictConfig, output_dir: Path, iterations: int, n_step: int) -> None:
    choices = HydraConfig.get().runtime.choices
    log.info(
        "case %s | teacher %s | %s MDP | seed %s | %d iterations x %d steps -> %s",
        choices.get("case"),
        choices.get("teacher"),
        "product" if cfg.env.get("product") else "plain",
        cfg.seed,
        iterations,
        n_step,
        output_dir,
        extra={"seed": cfg.seed},
    )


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


@hydra.main(version_base=None, config_path="conf", config_name="config")
def main(cfg: DictConfig) -> float:
    output_dir = Path(HydraConfig.get().runtime.output_dir)
    with exclusive(output_dir):
        return _main(cfg, output_dir)


def _stop(err: RunFailed) -> None:
    log.error("%s", err)
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        raise err  # the launcher records this job as failed and goes on with the others
    sys.exit(err.code)


def _main(cfg: DictConfig, output_dir: Path) -> float:
    try:
        runner, plan = check(cfg, output_dir)
    except RunFailed as err:
        record_refusal(cfg, output_dir, err)
        _stop(err)
    with hydra_run.log_file(output_dir):
        try:
            return run(cfg, output_dir, runner, plan)
        except RunFailed as err:
            record_failure(output_dir, err.code, str(err))
            _stop(err)
        except Exception as err:
            record_failure(output_dir, 1, f"{type(err).__name__}: {err}")
            raise
    raise AssertionError("unreachable")  # _stop exits or raises


def _unknown_option(err: MissingConfigException) -> str:
    """One line for ``case=nonexistent``: the group as the user wrote it and its options."""
    missing = err.missing_cfg_file or ""
    if err.options is None or "/" not in missing:  # the primary config (--config-name)
        return f"--config-name: no config {missing!r} in the config search path"
    group, option = missing.rsplit("/", 1)
    return f"{group}: no option {option!r}; allowed: {', '.join(sorted(err.options))}"


def _composition_error(err: ConfigCompositionException) -> str | None:
    """One line for an override Hydra could not merge (``teacher.epsilon=abc``, a key the
    schema does not have): the key and what is wrong; None for other composition errors."""
    cause = err.__cause__
    while cause is not None and not isinstance(cause, OmegaConfBaseException):
        cause = cause.__cause__
    key = full_key(cause) if cause is not None else None
    if key is None:
        return None
    line = f"{key}: {first_line(cause)}"
    if "is not in struct" in line:  # an untyped node (case): the key can be added
        line += f" (to add it: +{key}=<value>)"
    return line


def cli() -> None:
    """``python -m rmsprl``: the Hydra app, with the allow-list on every ``_target_`` Hydra
    resolves, and an unknown config group option or an override Hydra cannot merge (a value
    of the wrong type, a key the schema lacks) in the app's one-line form (exit code 2).

    Hydra prints a composition error over several lines and exits 1 itself; told
    ``HYDRA_FULL_ERROR``, it raises the error instead, which is caught here. Any other error is
    handed back to Hydra's own report.
    """
    targets.guard_hydra()
    user_setting = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        main()
    except Exception as err:
        line = (
            _unknown_option(err)
            if isinstance(err, MissingConfigException)
            else _composition_error(err)
            if isinstance(err, ConfigCompositionException)
            else None
        )
        if line is not None:
            print(f"rmsprl: invalid config: {line}", file=sys.stderr)
            sys.exit(2)
        if user_setting is not None:
            raise
        os.environ.pop("HYDRA_FULL_ERROR")
        run_and_report(functools.partial(_raise, err))
    finally:
        if user_setting is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = user_setting


def _raise(err: Exception) -> None:
    raise err


if __name__ == "__main__":
    cli()
