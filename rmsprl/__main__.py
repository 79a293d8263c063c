"""Entry point: ``python -m rmsprl case=two_door teacher=rm_sprl budget=quick seed=1`` (or the
``rmsprl`` console script).

Validate → instantiate everything (:mod:`rmsprl.app.build`) → run → say where the results are,
each step of the job's life as :mod:`rmsprl.app.jobs` has it; this module keeps the command line,
Hydra's entry point and the one-line errors. Nothing below it reads the config object: the
runner, teachers, envs and learner get plain objects. This module imports nothing heavy, so
that a bad value is refused within a few seconds; torch, SB3, the envs and JAX come with
:mod:`rmsprl.app.build`, once the config has passed the checks that need none of them.
"""

from __future__ import annotations

import functools
import logging
import os
import sys
import warnings
from pathlib import Path

import hydra
from hydra._internal.utils import run_and_report
from hydra.core.hydra_config import HydraConfig
from hydra.errors import ConfigCompositionException, MissingConfigException
from hydra.types import RunMode
from omegaconf import DictConfig
from omegaconf.errors import OmegaConfBaseException

from rmsprl import targets
from rmsprl.app.cli_help import CHOICES
from rmsprl.app.jobs import RunFailed, check, exclusive, record_failure, record_refusal, run
from rmsprl.config_errors import first_line, unknown_key
from rmsprl.errors import ConfigError, cause_of, full_key
from rmsprl.rundir import hydra_run
from rmsprl.rundir.layout import RunPathError

log = logging.getLogger("rmsprl")


@hydra.main(version_base=None, config_path="conf", config_name="config")
def main(cfg: DictConfig) -> float:
    output_dir = Path(HydraConfig.get().runtime.output_dir)
    with exclusive(output_dir):
        return _main(cfg, output_dir)


def _stop(err: RunFailed) -> None:
    """End the job on ``err``: a multirun's job is recorded failed and the sweep goes on; a
    single run's refusal (exit code 2) is the command line's one line, as every other bad
    input's (``rmsprl: invalid config: …``), and its run error (3) a line of its log."""
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        log.error("%s", err)
        raise err  # the launcher records this job as failed and goes on with the others
    if err.code == 2:
        print(f"rmsprl: {err}", file=sys.stderr)
    else:
        log.error("%s", err)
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
    groups = [*CHOICES, "hydra/launcher", "hydra/sweeper"]
    return f"{key}: {unknown_key(cause, groups) or first_line(cause)}"


def _flag_clash(err: Exception) -> str | None:
    """One line for Hydra's flags given together (``-m`` with ``--cfg``); None otherwise."""
    if not isinstance(err, ValueError) or not str(err).startswith("Only one of --run"):
        return None
    given = [a for a in sys.argv[1:] if a.split("=")[0] in _MODE_FLAGS]
    return (
        f"{' and '.join(given) or 'the command line'}: one of --run, --multirun, --cfg, --info "
        "and --shell-completion at a time; to see a job's config, drop -m and give one value "
        "per setting"
    )


_MODE_FLAGS = frozenset(
    {"--run", "-r", "--multirun", "-m", "--cfg", "-c", "--info", "-i", "--shell-completion", "-sc"}
)


def _setting_error(err: Exception) -> str | None:
    """One line for a multirun job's directory out of its root and for a launcher's or
    sweeper's setting it refuses (:class:`~rmsprl.errors.ConfigError`), which Hydra reports
    over several lines; None for other errors."""
    if cause_of(err, RunFailed) is not None:
        return None  # a job's own failure, which it has reported: Hydra's report of the sweep
    cause = cause_of(err, RunPathError) or cause_of(err, ConfigError)
    return None if cause is None else str(cause)


def cli() -> None:
    """``python -m rmsprl``: the Hydra app, with the allow-list on every ``_target_`` Hydra
    resolves, and an unknown config group option or an override Hydra cannot merge (a value
    of the wrong type, a key the schema lacks) in the app's one-line form (exit code 2).

    Hydra prints a composition error over several lines and exits 1 itself; told
    ``HYDRA_FULL_ERROR``, it raises the error instead, which is caught here. Any other error is
    handed back to Hydra's own report.
    """
    targets.guard_hydra()
    # conf/hydra/sweeper/tpe.yaml's sampler uses TPESampler's constant_liar (trials run at once
    # draw apart), which Optuna 2 calls experimental each time it is built.
    warnings.filterwarnings("ignore", message="``constant_liar`` option is an experimental")
    logging.getLogger("alembic").setLevel(logging.WARNING)  # Optuna's storage: plugin set-up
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
            else _setting_error(err)
        )
        if line is not None:
            print(f"rmsprl: invalid config: {line}", file=sys.stderr)
            sys.exit(2)
        if (clash := _flag_clash(err)) is not None:
            print(f"rmsprl: {clash}", file=sys.stderr)
            sys.exit(2)
        if user_setting is not None:
            raise
        if (failed := cause_of(err, RunFailed)) is not None:
            # A multirun's job failed: each failed job logged its line and wrote failure.json;
            # Hydra re-raises the first at the sweep's end, which is one line here too.
            print(f"rmsprl: a job of the multirun failed: {failed}", file=sys.stderr)
            sys.exit(1)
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
